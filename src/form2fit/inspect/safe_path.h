#pragma once
/// Which files the inspector may serve: only regular files under the folders it was given, named by
/// a relative path. The one check every file request goes through (server.h, inspector.h).

#include <filesystem>
#include <optional>
#include <string>
#include <string_view>

namespace form2fit::inspect {

/// `relative` resolved under `root`, or nothing (and `why`, when given, says why) when it is empty,
/// holds a NUL byte, a backslash or a percent sign (encoded names are decoded once, by the
/// server, before this), is absolute, has a "." or ".." component, or resolves (symbolic links
/// followed) to anything but an existing regular file inside `root`'s own resolved folder.
std::optional<std::filesystem::path> ResolveUnder(const std::filesystem::path& root, std::string_view relative, std::string* why = nullptr);

/// The content type the inspector serves a file name's extension as (.png, .json, .csv, .txt,
/// .html, .js, .css); empty for any other, which is not served.
std::string ContentTypeOf(const std::filesystem::path& name);

}  // namespace form2fit::inspect
