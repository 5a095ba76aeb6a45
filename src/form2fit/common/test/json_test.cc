#include "form2fit/common/json.h"

#include <sys/resource.h>
#include <unistd.h>

#include <csignal>
#include <filesystem>
#include <fstream>
#include <string>

#include <gtest/gtest.h>

#include "form2fit/common/error.h"

namespace form2fit {
namespace {

namespace fs = std::filesystem;

fs::path FreshDir(const std::string& name) {
  const fs::path dir = fs::temp_directory_path() / ("form2fit_json_test_" + name + "_" + std::to_string(::getpid()));
  fs::remove_all(dir);
  fs::create_directories(dir);
  return dir;
}

std::string Contents(const fs::path& path) {
  std::ifstream in(path, std::ios::binary);
  return std::string((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
}

// A file-size limit (RLIMIT_FSIZE, with SIGXFSZ ignored) makes write() fail part-way, as a full
// disk does, for this process only; restored on scope exit.
class FileSizeLimit {
 public:
  explicit FileSizeLimit(rlim_t bytes) {
    getrlimit(RLIMIT_FSIZE, &old_);
    old_handler_ = std::signal(SIGXFSZ, SIG_IGN);
    rlimit lim = old_;
    lim.rlim_cur = bytes;
    setrlimit(RLIMIT_FSIZE, &lim);
  }
  ~FileSizeLimit() {
    setrlimit(RLIMIT_FSIZE, &old_);
    std::signal(SIGXFSZ, old_handler_);
  }

 private:
  rlimit old_{};
  void (*old_handler_)(int) = SIG_DFL;
};

TEST(WriteFileAtomic, ReplacesTheFileWhole) {
  const fs::path dir = FreshDir("replace");
  WriteFileAtomic(dir / "a.txt", "first");
  WriteFileAtomic(dir / "a.txt", "second, longer");
  EXPECT_EQ(Contents(dir / "a.txt"), "second, longer");
  EXPECT_FALSE(fs::exists(dir / "a.txt.tmp"));
  fs::remove_all(dir);
}

TEST(WriteFileAtomic, AWriteThatFailsPartWaySaysWhyKeepsTheOldFileAndLeavesNoTemporary) {
  const fs::path dir = FreshDir("fail");
  WriteFileAtomic(dir / "a.txt", "old contents");
  try {
    const FileSizeLimit limit(4096);
    WriteFileAtomic(dir / "a.txt", std::string(100000, 'x'));
    FAIL() << "no error";
  } catch (const WriteError& e) {
    const std::string what = e.what();
    EXPECT_NE(what.find((dir / "a.txt.tmp").string() + ": write failed: File too large"), std::string::npos) << what;
  }
  EXPECT_EQ(Contents(dir / "a.txt"), "old contents");
  EXPECT_FALSE(fs::exists(dir / "a.txt.tmp"));
  fs::remove_all(dir);
}

TEST(WriteFileAtomic, AFolderThatDoesNotExistIsAWriteErrorNamingTheFile) {
  const fs::path dir = FreshDir("missing");
  try {
    WriteFileAtomic(dir / "no" / "a.txt", "x");
    FAIL() << "no error";
  } catch (const WriteError& e) {
    EXPECT_NE(std::string(e.what()).find("a.txt.tmp: cannot write file: No such file or directory"), std::string::npos) << e.what();
  }
  fs::remove_all(dir);
}

// nlohmann's parse errors quote the bytes last read; from a corrupt file they may be any bytes,
// which would make `data check --json` fail to print its report (fuzz/regressions/dataset).
TEST(ReadJsonFile, AParseErrorQuotesTheFilesBytesPrintably) {
  const fs::path dir = FreshDir("parse");
  std::ofstream(dir / "bad.json", std::ios::binary) << "{\"a\": [2\xff\xfe]}";
  try {
    ReadJsonFile(dir / "bad.json");
    FAIL() << "no error";
  } catch (const InputError& e) {
    const std::string what = e.what();
    EXPECT_NE(what.find((dir / "bad.json").string() + ": not valid JSON"), std::string::npos) << what;
    EXPECT_NE(what.find("\\xff"), std::string::npos) << what;
    for (const char c : what) EXPECT_TRUE(c >= 0x20 && c < 0x7f) << what;
    EXPECT_NO_THROW((void)Json(what).dump());
  }
  fs::remove_all(dir);
}

}  // namespace
}  // namespace form2fit
