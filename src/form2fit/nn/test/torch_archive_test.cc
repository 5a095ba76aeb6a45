#include "form2fit/nn/torch_archive.h"

#include <unistd.h>

#include <filesystem>
#include <fstream>

#include <gtest/gtest.h>

#include "form2fit/common/error.h"
#include "form2fit/nn/networks.h"
#include "form2fit/perception/test/test_util.h"

namespace form2fit::nn {
namespace {

namespace fs = std::filesystem;
using perception::testing::MessageOf;

struct SavedNetwork {
  fs::path dir, path;
  std::string bytes;
};

SavedNetwork Save(const std::string& name) {
  SavedNetwork s;
  s.dir = fs::temp_directory_path() / ("form2fit_torch_archive_" + name + "_" + std::to_string(::getpid()));
  fs::remove_all(s.dir);
  fs::create_directories(s.dir);
  s.path = s.dir / "suction.pt";
  NetworkOptions o = ProfileNetworkOptions("cpu");
  o.base_channels = 2;
  Fcn net = MakeMapNetwork(o);
  SaveNetwork(net, s.path);
  std::ifstream in(s.path, std::ios::binary);
  s.bytes.assign(std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>());
  return s;
}

void Write(const fs::path& path, const std::string& bytes) { std::ofstream(path, std::ios::binary).write(bytes.data(), std::streamsize(bytes.size())); }

Fcn SmallMapNetwork() {
  NetworkOptions o = ProfileNetworkOptions("cpu");
  o.base_channels = 2;
  return MakeMapNetwork(o);
}

TEST(TorchArchive, WhatSaveNetworkWritesReadsBackWholeAndLoads) {
  const SavedNetwork s = Save("whole");
  EXPECT_EQ(ReadTorchArchive(s.path, "network weights"), s.bytes);
  Fcn net = SmallMapNetwork();
  EXPECT_NO_THROW(LoadNetwork(net, s.path));
  fs::remove_all(s.dir);
}

TEST(TorchArchive, ATruncatedFileIsRefusedByName) {
  const SavedNetwork s = Save("truncated");
  for (const size_t keep : {s.bytes.size() - 1, s.bytes.size() / 2, size_t{10}, size_t{0}}) {
    Write(s.path, s.bytes.substr(0, keep));
    const std::string m = MessageOf([&] { ReadTorchArchive(s.path, "network weights"); });
    EXPECT_NE(m.find(s.path.string() + ": cannot read network weights: not a complete libtorch archive"), std::string::npos) << keep << ": " << m;
  }
  fs::remove_all(s.dir);
}

// The finding of fuzz/regressions/model: a directory size libtorch's reader would allocate whole.
TEST(TorchArchive, ADirectoryClaimingMoreThanTheFileIsRefusedBeforeLibtorchAllocatesIt) {
  const SavedNetwork s = Save("directory");
  std::string bad = s.bytes;
  const size_t end64 = bad.rfind(std::string("PK\x06\x06", 4));
  ASSERT_NE(end64, std::string::npos);
  for (int i = 0; i < 8; ++i) bad[end64 + 40 + i] = i < 5 ? '\x7f' : '\0';  // the directory's size: ~0.5 TB
  Write(s.path, bad);
  const std::string m = MessageOf([&] { Fcn net = SmallMapNetwork(); LoadNetwork(net, s.path); });
  EXPECT_NE(m.find("not a complete libtorch archive (its directory claims"), std::string::npos) << m;
  fs::remove_all(s.dir);
}

TEST(TorchArchive, ARecordReachingPastTheEndIsRefused) {
  const SavedNetwork s = Save("record");
  std::string bad = s.bytes;
  const size_t central = bad.find(std::string("PK\x01\x02", 4));
  ASSERT_NE(central, std::string::npos);
  for (const int field : {20, 24})  // compressed and uncompressed sizes of the first record
    for (int i = 0; i < 4; ++i) bad[central + field + i] = i == 3 ? '\x10' : '\0';
  Write(s.path, bad);
  const std::string m = MessageOf([&] { ReadTorchArchive(s.path, "network weights"); });
  EXPECT_NE(m.find("claims 268435456 bytes"), std::string::npos) << m;
  fs::remove_all(s.dir);
}

// fuzz/regressions/model/directory_claims_27_gb: one changed byte in the pickled module state
// made libtorch's unpickler ask for 27 GB (std::bad_alloc in a release build, an abort under
// AddressSanitizer); the record's CRC-32 catches it first.
TEST(TorchArchive, AChangedByteInAStoredRecordIsCaughtByItsCrc) {
  const SavedNetwork s = Save("crc");
  std::string bad = s.bytes;
  const size_t pkl = bad.find("data.pkl");  // the first occurrence is its local header's name
  ASSERT_NE(pkl, std::string::npos);
  const size_t at = pkl + 8 + 64;  // inside the record (after the name and the alignment padding)
  bad[at] = static_cast<char>(bad[at] ^ 0x40);
  Write(s.path, bad);
  const std::string m = MessageOf([&] { Fcn net = SmallMapNetwork(); LoadNetwork(net, s.path); });
  EXPECT_NE(m.find("is damaged: its CRC-32 does not match"), std::string::npos) << m;
  fs::remove_all(s.dir);
}

// fuzz/regressions/model/torchscript_parser_segv: a changed byte in a deflated record (the
// module's TorchScript source) crashed libtorch's parser; the record is inflated and its CRC-32
// checked first.
TEST(TorchArchive, AChangedByteInADeflatedRecordIsCaughtByItsCrc) {
  const SavedNetwork s = Save("deflated");
  std::string bad = s.bytes;
  const std::string name = "archive/code/__torch__.py";
  const size_t at_name = bad.find(name);  // in its local header, which starts 30 bytes before
  ASSERT_NE(at_name, std::string::npos);
  const size_t local = at_name - 30;
  ASSERT_EQ(bad.substr(local, 4), std::string("PK\x03\x04", 4));
  ASSERT_EQ(static_cast<unsigned char>(bad[local + 8]), 8u) << "the source record is no longer deflated";
  const auto le16 = [&](size_t at) { return size_t(static_cast<unsigned char>(bad[at])) | size_t(static_cast<unsigned char>(bad[at + 1])) << 8; };
  const size_t data = local + 30 + le16(local + 26) + le16(local + 28);
  bad[data + 5] = static_cast<char>(bad[data + 5] ^ 0x01);
  Write(s.path, bad);
  const std::string m = MessageOf([&] { Fcn net = SmallMapNetwork(); LoadNetwork(net, s.path); });
  EXPECT_NE(m.find("record '" + name + "' is damaged: its CRC-32 does not match"), std::string::npos) << m;
  fs::remove_all(s.dir);
}

TEST(TorchArchive, AMissingFileIsAMissingFileError) {
  EXPECT_THROW(ReadTorchArchive("/nonexistent/suction.pt", "network weights"), MissingFileError);
}

}  // namespace
}  // namespace form2fit::nn
