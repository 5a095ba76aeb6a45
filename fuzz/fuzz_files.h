#pragma once
/// Folders as fuzzer inputs. form2fit reads folders (a kit file and its meshes, a camera frame, a
/// dataset, a model); a fuzz target gets one byte string, so a folder travels packed:
///
///   record*   record = [u8 n][n bytes: relative path][u32 little-endian size][size bytes]
///
/// Unpacking is total: any byte string gives some folder. A record cut short ends the pack (its
/// file is written with the bytes there are); a path that would leave the folder or is not made of
/// [A-Za-z0-9._-] components is skipped. Seeds are packed from folders the tool writes
/// (form2fit_fuzz_pack, scripts/fuzz.sh).

#include <cstddef>
#include <cstdint>
#include <filesystem>
#include <string>

namespace form2fit::fuzz {

/// Most files one input unpacks to, and their deepest path (a dataset step's truth/ files are 4).
inline constexpr int kMaxFiles = 64;
inline constexpr int kMaxDepth = 4;

/// Writes the records of `data` under `dir` (which must exist and be empty). Returns the files
/// written.
int UnpackFiles(const uint8_t* data, size_t size, const std::filesystem::path& dir);

/// Every regular file under `dir`, in sorted path order, as records.
/// @throws InputError for a path UnpackFiles would skip or a file over 4 GiB.
std::string PackFiles(const std::filesystem::path& dir);

/// This process's scratch folder for unpacked inputs, in /dev/shm when there is one (no disk I/O
/// per input), removed at exit.
class ScratchDir {
 public:
  explicit ScratchDir(const std::string& name);
  ~ScratchDir();
  ScratchDir(const ScratchDir&) = delete;
  ScratchDir& operator=(const ScratchDir&) = delete;
  /// The folder emptied, for the next input.
  const std::filesystem::path& Fresh();

 private:
  std::filesystem::path dir_;
};

}  // namespace form2fit::fuzz
