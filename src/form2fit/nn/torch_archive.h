#pragma once
/// The container of libtorch's weight files (torch::save): a zip archive of stored tensor records
/// (deflated code and debug records) with a zip64 end record. libtorch's reader trusts the sizes
/// in the archive's directory and the lengths in its pickled records, checks no CRC, and allocates
/// what they claim (corrupt files asked for 27 GB and more: fuzz/regressions/model,
/// docs/RELIABILITY.md), so weight files are checked here first, without libtorch.

#include <filesystem>
#include <string>

namespace form2fit::nn {

/// The bytes of a weight file whose zip directory is consistent: the end record (or its zip64
/// form) inside the file, every directory entry a stored record with a matching CRC-32 (or a
/// deflated one no larger than deflate can expand it) whose local header and data lie inside the
/// file. `what` names the contents in messages ("network weights").
/// @throws MissingFileError for a missing file, InputError "PATH: cannot read WHAT: not a
/// complete libtorch archive (...)" for anything else.
std::string ReadTorchArchive(const std::filesystem::path& path, const std::string& what);

}  // namespace form2fit::nn
