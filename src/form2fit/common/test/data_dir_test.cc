#include "form2fit/common/data_dir.h"

#include <cstdlib>
#include <optional>
#include <string>

#include <gtest/gtest.h>

#include "form2fit/common/error.h"

namespace form2fit {
namespace {

namespace fs = std::filesystem;

/// Sets an environment variable for one scope and restores the old value after.
class ScopedEnv {
 public:
  ScopedEnv(const char* name, const char* value) : name_(name) {
    if (const char* old = std::getenv(name)) old_ = old;
    if (value) setenv(name, value, 1); else unsetenv(name);
  }
  ~ScopedEnv() {
    if (old_) setenv(name_, old_->c_str(), 1); else unsetenv(name_);
  }

 private:
  const char* name_;
  std::optional<std::string> old_;
};

TEST(DataDir, FindsTheBuildTreesDataBesideTheProgramNotInTheSourceTree) {
  const ScopedEnv unset("FORM2FIT_DATA", nullptr);
  const fs::path dir = DataDir();
  // The test program lives in the build folder; its data folder is build/share/form2fit.
  EXPECT_EQ(fs::weakly_canonical(dir), fs::weakly_canonical(ProgramPath().parent_path() / "share" / "form2fit"));
  EXPECT_TRUE(fs::is_regular_file(dir / "kits" / "fruits.json"));
  EXPECT_TRUE(fs::is_regular_file(dir / "models" / "fruits" / "model.json"));
}

TEST(DataDir, TheEnvironmentVariableComesFirstAndAMissingFolderIsNamed) {
  const fs::path tmp = fs::temp_directory_path() / "form2fit_data_dir_test";
  fs::create_directories(tmp);
  {
    const ScopedEnv set("FORM2FIT_DATA", tmp.c_str());
    EXPECT_EQ(DataDir(), tmp);
  }
  {
    const ScopedEnv set("FORM2FIT_DATA", (tmp / "missing").c_str());
    try {
      DataDir();
      FAIL() << "no error for a missing FORM2FIT_DATA folder";
    } catch (const InputError& e) {
      EXPECT_EQ(std::string(e.what()), "FORM2FIT_DATA: " + (tmp / "missing").string() + ": no such folder");
    }
  }
  fs::remove_all(tmp);
}

}  // namespace
}  // namespace form2fit
