#include "form2fit/nn/torch_archive.h"

#include <array>
#include <cstdint>
#include <limits>
#include <fstream>
#include <optional>

#include <fmt/format.h>
#include <zlib.h>

#include "form2fit/common/error.h"
#include "form2fit/common/strings.h"

namespace form2fit::nn {
namespace {

// Zip record signatures and fixed sizes (APPNOTE.TXT 4.3).
constexpr uint32_t kLocalHeader = 0x04034b50, kCentralHeader = 0x02014b50, kEndRecord = 0x06054b50;
constexpr uint32_t kZip64EndRecord = 0x06064b50, kZip64Locator = 0x07064b50;
constexpr size_t kLocalHeaderSize = 30, kCentralHeaderSize = 46, kEndRecordSize = 22, kZip64LocatorSize = 20, kZip64EndSize = 56;
constexpr size_t kMaxCommentSize = 0xffff;
constexpr uint64_t kStored = 0, kDeflated = 8, kMaxDeflateRatio = 1032;

class Bytes {
 public:
  explicit Bytes(const std::string& b) : b_(b) {}
  size_t size() const { return b_.size(); }
  bool Has(uint64_t at, uint64_t n) const { return at <= b_.size() && n <= b_.size() - at; }
  uint64_t Le(uint64_t at, int n) const {  // little-endian, the caller checked Has(at, n)
    uint64_t v = 0;
    for (int i = n - 1; i >= 0; --i) v = (v << 8) | static_cast<unsigned char>(b_[at + i]);
    return v;
  }

 private:
  const std::string& b_;
};

struct Directory {
  uint64_t entries = 0, offset = 0, size = 0;
};

// The central directory's place, from the end record, or the zip64 end record it points to.
std::optional<Directory> FindDirectory(const Bytes& b, std::string* why) {
  if (b.size() < kEndRecordSize) {
    *why = "shorter than a zip end record";
    return std::nullopt;
  }
  const uint64_t lowest = b.size() - kEndRecordSize > kMaxCommentSize ? b.size() - kEndRecordSize - kMaxCommentSize : 0;
  for (uint64_t at = b.size() - kEndRecordSize + 1; at-- > lowest;) {
    if (b.Le(at, 4) != kEndRecord || at + kEndRecordSize + b.Le(at + 20, 2) != b.size()) continue;
    Directory d{b.Le(at + 10, 2), b.Le(at + 16, 4), b.Le(at + 12, 4)};
    if (at >= kZip64LocatorSize && b.Le(at - kZip64LocatorSize, 4) == kZip64Locator) {
      const uint64_t end64 = b.Le(at - kZip64LocatorSize + 8, 8);
      if (!b.Has(end64, kZip64EndSize) || b.Le(end64, 4) != kZip64EndRecord) {
        *why = "its zip64 end record is missing";
        return std::nullopt;
      }
      d = Directory{b.Le(end64 + 32, 8), b.Le(end64 + 48, 8), b.Le(end64 + 40, 8)};
    }
    return d;
  }
  *why = "no zip end record (a truncated or foreign file)";
  return std::nullopt;
}

uint32_t Crc32(const char* data, uint64_t n) {
  return static_cast<uint32_t>(crc32_z(0L, reinterpret_cast<const Bytef*>(data), static_cast<z_size_t>(n)));
}

// Whether a raw deflate stream inflates to exactly `size` bytes of CRC-32 `crc`; inflated through
// a small buffer, so a record claiming gigabytes allocates nothing.
bool InflatesTo(const char* data, uint64_t n, uint64_t size, uint32_t crc) {
  if (n > std::numeric_limits<uInt>::max()) return false;  // no deflated record of libtorch's is near 4 GB
  z_stream z{};
  if (inflateInit2(&z, -MAX_WBITS) != Z_OK) return false;
  z.next_in = reinterpret_cast<Bytef*>(const_cast<char*>(data));
  z.avail_in = static_cast<uInt>(n);
  std::array<Bytef, 1 << 16> chunk;
  uLong running = crc32_z(0L, Z_NULL, 0);
  uint64_t total = 0;
  int rc = Z_OK;
  while (rc == Z_OK && total <= size) {
    z.next_out = chunk.data();
    z.avail_out = static_cast<uInt>(chunk.size());
    rc = inflate(&z, Z_NO_FLUSH);
    const size_t got = chunk.size() - z.avail_out;
    running = crc32_z(running, chunk.data(), got);
    total += got;
    if (rc == Z_OK && got == 0 && z.avail_in == 0) break;  // input ended before the stream did
  }
  inflateEnd(&z);
  return rc == Z_STREAM_END && total == size && static_cast<uint32_t>(running) == crc;
}

// The zip64 extra field's values for the central entry's fields that are 0xffffffff.
bool ReadZip64Extra(const Bytes& b, uint64_t extra, uint64_t extra_len, uint64_t* uncompressed, uint64_t* compressed, uint64_t* local) {
  for (uint64_t at = extra; at + 4 <= extra + extra_len;) {
    const uint64_t id = b.Le(at, 2), len = b.Le(at + 2, 2);
    if (at + 4 + len > extra + extra_len) return false;
    if (id == 0x0001) {
      uint64_t p = at + 4;
      for (uint64_t* v : {uncompressed, compressed, local}) {
        if (*v != 0xffffffffu) continue;
        if (p + 8 > at + 4 + len) return false;
        *v = b.Le(p, 8);
        p += 8;
      }
      return true;
    }
    at += 4 + len;
  }
  return *uncompressed != 0xffffffffu && *compressed != 0xffffffffu && *local != 0xffffffffu;
}

}  // namespace

std::string ReadTorchArchive(const std::filesystem::path& path, const std::string& what) {
  std::error_code ec;
  if (!std::filesystem::is_regular_file(path, ec)) throw MissingFileError(fmt::format("{}: cannot read {}: no such file", path.string(), what));
  std::ifstream in(path, std::ios::binary);
  std::string bytes((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  if (!in.good() && !in.eof()) throw InputError(fmt::format("{}: cannot read {}: read failed", path.string(), what));
  auto fail = [&](const std::string& why) {
    throw InputError(fmt::format("{}: cannot read {}: not a complete libtorch archive ({})", path.string(), what, why));
  };
  const Bytes b(bytes);
  std::string why;
  const std::optional<Directory> dir = FindDirectory(b, &why);
  if (!dir) fail(why);
  if (!b.Has(dir->offset, dir->size)) fail(fmt::format("its directory claims {} bytes at {}, the file has {}", dir->size, dir->offset, b.size()));
  if (dir->entries == 0 || dir->entries > dir->size / kCentralHeaderSize) fail(fmt::format("its directory claims {} records", dir->entries));
  uint64_t at = dir->offset;
  for (uint64_t i = 0; i < dir->entries; ++i) {
    if (!b.Has(at, kCentralHeaderSize) || b.Le(at, 4) != kCentralHeader) fail(fmt::format("directory record {} is damaged", i));
    const uint64_t method = b.Le(at + 10, 2), name_len = b.Le(at + 28, 2), extra_len = b.Le(at + 30, 2), comment_len = b.Le(at + 32, 2);
    uint64_t compressed = b.Le(at + 20, 4), uncompressed = b.Le(at + 24, 4), local = b.Le(at + 42, 4);
    if (!b.Has(at + kCentralHeaderSize, name_len + extra_len + comment_len)) fail(fmt::format("directory record {} is cut off", i));
    if (!ReadZip64Extra(b, at + kCentralHeaderSize + name_len, extra_len, &uncompressed, &compressed, &local))
      fail(fmt::format("directory record {} has a damaged zip64 field", i));
    const std::string name = PrintableText(bytes.substr(at + kCentralHeaderSize, name_len));
    // Tensors are stored; the code and debug records are deflated, which expands at most 1032:1.
    if (!((method == kStored && compressed == uncompressed) || (method == kDeflated && uncompressed <= kMaxDeflateRatio * compressed + 64)))
      fail(fmt::format("record '{}' claims {} bytes from {} by method {}", name, uncompressed, compressed, method));
    if (!b.Has(local, kLocalHeaderSize) || b.Le(local, 4) != kLocalHeader) fail(fmt::format("record '{}' has no local header at {}", name, local));
    const uint64_t data = local + kLocalHeaderSize + b.Le(local + 26, 2) + b.Le(local + 28, 2);
    if (!b.Has(data, compressed)) fail(fmt::format("record '{}' claims {} bytes at {}, the file has {}", name, compressed, data, b.size()));
    // libtorch checks no CRC: a changed byte in a stored record (the pickled module state) would
    // reach its unpickler, which allocates whatever lengths it reads, and one in a deflated record
    // (the module's TorchScript source) its parser, which can crash on it.
    const uint32_t crc = static_cast<uint32_t>(b.Le(at + 16, 4));
    if (method == kStored ? Crc32(bytes.data() + data, compressed) != crc
                          : !InflatesTo(bytes.data() + data, compressed, uncompressed, crc))
      fail(fmt::format("record '{}' is damaged: its CRC-32 does not match", name));
    at += kCentralHeaderSize + name_len + extra_len + comment_len;
  }
  return bytes;
}

}  // namespace form2fit::nn
