#include "form2fit/common/json.h"

#include <fcntl.h>
#include <unistd.h>

#include <cerrno>
#include <cmath>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <sstream>

#include <fmt/format.h>

#include "form2fit/common/error.h"
#include "form2fit/common/strings.h"

namespace form2fit {

Json ReadJsonFile(const std::filesystem::path& path) {
  std::ifstream in(path);
  if (!in) {
    if (!std::filesystem::exists(path)) throw MissingFileError(fmt::format("{}: cannot open file", path.string()));
    throw InputError(fmt::format("{}: cannot open file", path.string()));
  }
  std::stringstream ss;
  ss << in.rdbuf();
  try {
    return Json::parse(ss.str());
  } catch (const Json::exception& e) {  // parse errors, and number overflow ("1e999") as out_of_range
    throw InputError(fmt::format("{}: not valid JSON: {}", path.string(), PrintableText(e.what())));  // it quotes the bytes read
  }
}

void WriteFileAtomic(const std::filesystem::path& path, const std::string& bytes) {
  std::filesystem::path tmp = path;
  tmp += ".tmp";
  // POSIX calls rather than a stream: a failed write says why (errno), and nothing is left behind.
  const int fd = ::open(tmp.c_str(), O_WRONLY | O_CREAT | O_TRUNC | O_CLOEXEC, 0644);
  if (fd < 0) throw WriteError(fmt::format("{}: cannot write file: {}", tmp.string(), std::strerror(errno)));
  auto fail = [&](const char* what) {
    const int err = errno;
    ::close(fd);
    std::error_code ec;
    std::filesystem::remove(tmp, ec);
    throw WriteError(fmt::format("{}: {}: {}{}", tmp.string(), what, std::strerror(err),
                                 err == ENOSPC || err == EDQUOT ? " (the file system is full)" : ""));
  };
  size_t done = 0;
  while (done < bytes.size()) {
    const ssize_t n = ::write(fd, bytes.data() + done, bytes.size() - done);
    if (n < 0 && errno == EINTR) continue;
    if (n <= 0) {
      if (n == 0) errno = EIO;
      fail("write failed");
    }
    done += size_t(n);
  }
  if (::close(fd) != 0) {
    const int err = errno;
    std::error_code ec;
    std::filesystem::remove(tmp, ec);
    throw WriteError(fmt::format("{}: write failed: {}", tmp.string(), std::strerror(err)));
  }
  std::error_code ec;
  std::filesystem::rename(tmp, path, ec);
  if (ec) {
    std::filesystem::remove(tmp, ec);
    throw WriteError(fmt::format("{}: cannot rename into place: {}", path.string(), ec.message()));
  }
}

void WriteJsonFile(const std::filesystem::path& path, const Json& json) {
  WriteFileAtomic(path, json.dump(2) + "\n");
}

std::string JsonField::Where() const {
  return path_.empty() ? context_ : fmt::format("{}: {}", context_, path_);
}

void JsonField::Fail(const std::string& problem) const {
  throw InputError(fmt::format("{}: {}", Where(), problem));
}

JsonField JsonField::At(const std::string& key) const {
  std::string sub = path_.empty() ? key : path_ + "." + key;
  if (!json_.is_object()) Fail("must be an object");
  auto it = json_.find(key);
  if (it == json_.end()) throw InputError(fmt::format("{}: {}: missing", context_, sub));
  return JsonField(*it, context_, sub);
}

JsonField JsonField::At(size_t index) const {
  if (!json_.is_array()) Fail("must be an array");
  if (index >= json_.size()) Fail(fmt::format("index {} out of range (size {})", index, json_.size()));
  return JsonField(json_[index], context_, fmt::format("{}[{}]", path_, index));
}

double JsonField::Number() const {
  if (!json_.is_number()) Fail(fmt::format("must be a number, got {}", json_.dump()));
  double v = json_.get<double>();
  if (!std::isfinite(v)) Fail("must be finite");
  return v;
}

double JsonField::NumberIn(double lo, double hi) const {
  double v = Number();
  if (v < lo || v > hi) Fail(fmt::format("must be in [{}, {}], got {}", lo, hi, v));
  return v;
}

int JsonField::Integer() const {
  if (!json_.is_number_integer()) Fail(fmt::format("must be an integer, got {}", json_.dump()));
  return json_.get<int>();
}

std::string JsonField::String() const {
  if (!json_.is_string()) Fail(fmt::format("must be a string, got {}", json_.dump()));
  return json_.get<std::string>();
}

bool JsonField::Bool() const {
  if (!json_.is_boolean()) Fail(fmt::format("must be true or false, got {}", json_.dump()));
  return json_.get<bool>();
}

void JsonField::ExpectArray(size_t min_size) const {
  if (!json_.is_array()) Fail(fmt::format("must be an array, got {}", json_.dump()));
  if (json_.size() < min_size) Fail(fmt::format("must have at least {} entries, got {}", min_size, json_.size()));
}

void JsonField::ExpectObject() const {
  if (!json_.is_object()) Fail("must be an object");
}

}  // namespace form2fit
