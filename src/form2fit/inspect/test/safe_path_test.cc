#include "form2fit/inspect/safe_path.h"

#include <fstream>

#include <gtest/gtest.h>

#include "form2fit/perception/test/test_util.h"

namespace form2fit::inspect {
namespace {

namespace fs = std::filesystem;
using perception::testing::TempDir;

void Touch(const fs::path& p) {
  fs::create_directories(p.parent_path());
  std::ofstream(p) << "x";
}

TEST(ResolveUnder, ServesRegularFilesInsideTheFolderOnly) {
  TempDir tmp("safe_path");
  const fs::path root = tmp.path() / "data", outside = tmp.path() / "outside";
  Touch(root / "seq_000000" / "step_00" / "before_gray.png");
  Touch(outside / "secret.txt");
  fs::create_directory_symlink(outside, root / "link_out");
  fs::create_directory_symlink(root / "seq_000000", root / "link_in");
  fs::create_symlink(outside / "secret.txt", root / "secret_link.txt");

  const auto ok = ResolveUnder(root, "seq_000000/step_00/before_gray.png");
  ASSERT_TRUE(ok);
  EXPECT_EQ(*ok, fs::canonical(root / "seq_000000" / "step_00" / "before_gray.png"));
  EXPECT_TRUE(ResolveUnder(root, "link_in/step_00/before_gray.png")) << "a link that stays inside";

  struct Case {
    std::string relative, why;
  };
  const std::vector<Case> refused = {
      {"", "no file named"},
      {"../outside/secret.txt", "'..'"},
      {"seq_000000/../../outside/secret.txt", "'..'"},
      {"./seq_000000/step_00/before_gray.png", "'.'"},
      {"/etc/passwd", "absolute"},
      {std::string("seq_000000/step_00/before_gray.png\0.txt", 39), "NUL"},
      {"seq_000000\\step_00\\before_gray.png", "backslash"},
      {"%2e%2e/outside/secret.txt", "encoded"},
      {"link_out/secret.txt", "outside"},
      {"secret_link.txt", "outside"},
      {"seq_000000/step_00", "not a regular file"},
      {"seq_000000/step_00/after_gray.png", "no such file"},
  };
  for (const Case& c : refused) {
    std::string why;
    EXPECT_FALSE(ResolveUnder(root, c.relative, &why)) << c.relative;
    EXPECT_NE(why.find(c.why), std::string::npos) << c.relative << ": " << why;
  }
  std::string why;
  EXPECT_FALSE(ResolveUnder(tmp.path() / "gone", "a.png", &why));
  EXPECT_EQ(why, "the folder is gone");
}

TEST(ResolveUnder, ContentTypesAreThoseOfTheFilesTheToolWrites) {
  EXPECT_EQ(ContentTypeOf("a/b/before_gray.png"), "image/png");
  EXPECT_EQ(ContentTypeOf("step.json"), "application/json");
  EXPECT_EQ(ContentTypeOf("train_log.csv"), "text/csv; charset=utf-8");
  EXPECT_EQ(ContentTypeOf("suction.pt"), "") << "weights are not served";
  EXPECT_EQ(ContentTypeOf("Makefile"), "");
}

}  // namespace
}  // namespace form2fit::inspect
