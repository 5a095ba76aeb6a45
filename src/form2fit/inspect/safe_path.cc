#include "form2fit/inspect/safe_path.h"

#include <map>
#include <system_error>

namespace form2fit::inspect {

namespace fs = std::filesystem;

namespace {

std::optional<fs::path> Refuse(std::string* why, std::string text) {
  if (why) *why = std::move(text);
  return std::nullopt;
}

/// `inner` lies inside `outer` (both resolved): `outer`'s components are a prefix of its own.
bool Inside(const fs::path& inner, const fs::path& outer) {
  auto i = inner.begin();
  for (auto o = outer.begin(); o != outer.end(); ++o, ++i) {
    if (o->empty()) continue;  // a trailing separator
    if (i == inner.end() || *i != *o) return false;
  }
  return true;
}

}  // namespace

std::optional<fs::path> ResolveUnder(const fs::path& root, std::string_view relative, std::string* why) {
  if (relative.empty()) return Refuse(why, "no file named");
  if (relative.find('\0') != std::string_view::npos) return Refuse(why, "a NUL byte in the file name");
  if (relative.find('\\') != std::string_view::npos) return Refuse(why, "a backslash in the file name");
  if (relative.find('%') != std::string_view::npos) return Refuse(why, "an encoded character in the file name after decoding");
  const fs::path rel(relative.begin(), relative.end());
  if (rel.is_absolute() || relative.front() == '/') return Refuse(why, "an absolute path");
  for (const fs::path& part : rel)
    if (part == ".." || part == ".") return Refuse(why, "a '.' or '..' component");
  std::error_code ec;
  const fs::path base = fs::canonical(root, ec);
  if (ec) return Refuse(why, "the folder is gone");
  const fs::path target = fs::canonical(base / rel, ec);
  if (ec) return Refuse(why, "no such file");
  if (!Inside(target, base)) return Refuse(why, "outside the folder (a link leads out)");
  if (!fs::is_regular_file(target, ec)) return Refuse(why, "not a regular file");
  return target;
}

std::string ContentTypeOf(const fs::path& name) {
  static const std::map<std::string, std::string> kTypes = {
      {".png", "image/png"},       {".json", "application/json"},       {".csv", "text/csv; charset=utf-8"},
      {".txt", "text/plain; charset=utf-8"}, {".html", "text/html; charset=utf-8"}, {".js", "text/javascript; charset=utf-8"},
      {".css", "text/css; charset=utf-8"}};
  const auto it = kTypes.find(name.extension().string());
  return it == kTypes.end() ? std::string() : it->second;
}

}  // namespace form2fit::inspect
