#include "fuzz_files.h"

#include <unistd.h>

#include <algorithm>
#include <cctype>
#include <cstring>
#include <fstream>
#include <vector>

#include <fmt/format.h>

#include "form2fit/common/error.h"

namespace fs = std::filesystem;

namespace form2fit::fuzz {
namespace {

// A relative path of at most kMaxDepth components of [A-Za-z0-9._-], none "." or "..".
bool SafeRelativePath(const std::string& name) {
  if (name.empty() || name.front() == '/' || name.back() == '/') return false;
  int depth = 0;
  size_t start = 0;
  while (start <= name.size()) {
    size_t end = name.find('/', start);
    if (end == std::string::npos) end = name.size();
    const std::string part = name.substr(start, end - start);
    if (part.empty() || part == "." || part == "..") return false;
    for (const char c : part)
      if (!(std::isalnum(static_cast<unsigned char>(c)) || c == '.' || c == '_' || c == '-')) return false;
    if (++depth > kMaxDepth) return false;
    start = end + 1;
  }
  return true;
}

}  // namespace

int UnpackFiles(const uint8_t* data, size_t size, const fs::path& dir) {
  size_t at = 0;
  int files = 0;
  while (at < size && files < kMaxFiles) {
    const size_t name_len = data[at++];
    if (at + name_len > size) break;
    const std::string name(reinterpret_cast<const char*>(data + at), name_len);
    at += name_len;
    uint32_t len = 0;
    for (int i = 0; i < 4 && at < size; ++i) len |= uint32_t(data[at++]) << (8 * i);
    const size_t n = std::min<size_t>(len, size - at);
    const uint8_t* bytes = data + at;
    at += n;
    if (!SafeRelativePath(name)) continue;
    const fs::path path = dir / name;
    std::error_code ec;
    fs::create_directories(path.parent_path(), ec);
    if (ec || fs::is_directory(path, ec)) continue;  // a file where a folder is, or the reverse
    std::ofstream out(path, std::ios::binary | std::ios::trunc);
    out.write(reinterpret_cast<const char*>(bytes), static_cast<std::streamsize>(n));
    if (out) ++files;
  }
  return files;
}

std::string PackFiles(const fs::path& dir) {
  std::vector<fs::path> paths;
  for (const auto& e : fs::recursive_directory_iterator(dir))
    if (e.is_regular_file()) paths.push_back(fs::relative(e.path(), dir));
  std::sort(paths.begin(), paths.end());
  if (paths.size() > size_t(kMaxFiles))
    throw InputError(fmt::format("{}: {} files, a pack holds at most {}", dir.string(), paths.size(), kMaxFiles));
  std::string pack;
  for (const fs::path& p : paths) {
    const std::string name = p.generic_string();
    if (!SafeRelativePath(name) || name.size() > 255) throw InputError(fmt::format("{}: '{}' cannot be packed", dir.string(), name));
    std::ifstream in(dir / p, std::ios::binary);
    const std::string bytes((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
    if (bytes.size() > 0xffffffffu) throw InputError(fmt::format("{}: over 4 GiB", (dir / p).string()));
    pack.push_back(static_cast<char>(name.size()));
    pack += name;
    for (int i = 0; i < 4; ++i) pack.push_back(static_cast<char>((bytes.size() >> (8 * i)) & 0xff));
    pack += bytes;
  }
  return pack;
}

ScratchDir::ScratchDir(const std::string& name) {
  const fs::path base = fs::is_directory("/dev/shm") ? fs::path("/dev/shm") : fs::temp_directory_path();
  dir_ = base / fmt::format("form2fit_fuzz_{}_{}", name, ::getpid());
}

ScratchDir::~ScratchDir() {
  std::error_code ec;
  fs::remove_all(dir_, ec);
}

const fs::path& ScratchDir::Fresh() {
  std::error_code ec;
  fs::remove_all(dir_, ec);
  fs::create_directories(dir_);
  return dir_;
}

}  // namespace form2fit::fuzz
