#include "form2fit/data/dataset_check.h"

#include <algorithm>
#include <cmath>

#include <gtest/gtest.h>

#include "form2fit/common/error.h"
#include "form2fit/data/test/test_datasets.h"

namespace form2fit::data {
namespace {

using namespace testing;  // NOLINT(build/namespaces): the shared test dataset
using perception::testing::Contains;
using perception::testing::MessageOf;
using perception::testing::TempDir;

TEST(Dataset, CheckCountsAndLabelQualityAreExactWhenTruthIsTheObjects) {
  TempDir tmp("dataset");
  const fs::path dir = tmp.path() / "ds";
  WriteDataset(dir);
  const DatasetCheck r = CheckDataset(dir);
  EXPECT_TRUE(r.problems.empty()) << r.ToJson().dump(2);
  EXPECT_TRUE(r.valid());
  EXPECT_EQ(r.sequences, 2);
  EXPECT_EQ(r.steps, 4);
  EXPECT_EQ(r.suction_attempts, 3 + 4);
  EXPECT_EQ(r.suction_successes, 4);
  EXPECT_EQ(r.resets_by_rewind, 1);
  EXPECT_EQ(r.corrections, 1);
  EXPECT_EQ(r.steps_with_truth, 4);
  EXPECT_EQ(r.hole_mask_iou_median, 1.0);
  EXPECT_EQ(r.object_mask_iou_median, 1.0);
  EXPECT_EQ(r.correspondences_on_object, 1.0);
  // The JSON `data check --json` prints: every field by name, "valid", null for a missing figure.
  const Json j = r.ToJson();
  EXPECT_EQ(j.at("suction_attempts"), 7);
  EXPECT_EQ(j.at("valid"), true);
  EXPECT_EQ(j.at("hole_mask_iou_median"), 1.0);
  EXPECT_TRUE(DatasetCheck{}.ToJson().at("correspondences_on_object").is_null());
}

TEST(Dataset, CheckMeasuresMasksAgainstTruthNotAgainstThemselves) {
  // Truth that disagrees with the image difference lowers the figure: the labels come from the
  // images, the truth only measures them.
  TempDir tmp("dataset");
  const fs::path dir = tmp.path() / "ds";
  const geometry::Workspace ws;
  auto seq = Sequence(ws, 200, 300);
  Label(seq[0].truth.labels_before, 100, 106, 50, 58, -1);  // truth says half of object 0
  DatasetWriter writer(dir, Info(), false);
  writer.WriteStep(0, 0, seq[0]);
  const DatasetCheck r = CheckDataset(dir);
  EXPECT_TRUE(r.problems.empty());
  EXPECT_EQ(r.sequences, 0) << "not finished";
  EXPECT_EQ(r.incomplete_sequences, 1);
  EXPECT_EQ(r.steps, 1);
  ASSERT_TRUE(r.hole_mask_iou_median);
  EXPECT_DOUBLE_EQ(*r.hole_mask_iou_median, 0.5);
  EXPECT_EQ(r.object_mask_iou_median, 1.0);
}

}  // namespace
}  // namespace form2fit::data
