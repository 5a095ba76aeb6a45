#include "form2fit/data/augment.h"

#include <algorithm>
#include <cmath>

#include <gtest/gtest.h>

#include "form2fit/common/error.h"
#include "form2fit/data/dataset_reader.h"
#include "form2fit/data/test/test_datasets.h"

namespace form2fit::data {
namespace {

using namespace testing;  // NOLINT(build/namespaces): the shared test dataset
using perception::testing::Contains;
using perception::testing::MessageOf;
using perception::testing::TempDir;

StepSample SyntheticSample(const geometry::Workspace& ws) {
  StepSample s;
  s.record = Sequence(ws, 200, 300)[0];
  s.labels = TimeReversalLabels(s.record.step, ws);
  return s;
}

std::vector<std::pair<double, double>> ObjectEnds(const StepLabels& l) {
  std::vector<std::pair<double, double>> out;
  for (const auto& c : l.correspondences) out.emplace_back(c.object_rc.x(), c.object_rc.y());
  std::sort(out.begin(), out.end());
  return out;
}

TEST(Augment, NinetyDegreesAndAShiftMoveThePickAndTheHoleMaskTogether) {
  const geometry::Workspace ws;
  const StepSample s = SyntheticSample(ws);
  const Eigen::Vector2d shift(5, -7);
  const StepSample a = AugmentKitHalf(s, ws, M_PI / 2, shift);

  // About the kit half's centre (180, 116): (dx, dy) = (54 - 116, 106 - 180) = (-62, -74) turns to
  // (74, -62): col 190, row 118; then shifted.
  EXPECT_TRUE(a.record.step.p_rc.isApprox(Eigen::Vector2d(123, 183), 1e-12)) << a.record.step.p_rc.transpose();
  EXPECT_TRUE(a.labels.place.rc.isApprox(a.record.step.p_rc, 1e-12));
  ASSERT_EQ(a.labels.suction_kit.size(), 3u);
  EXPECT_TRUE(a.labels.suction_kit[0].positive);
  EXPECT_TRUE(a.labels.suction_kit[0].rc.isApprox(a.record.step.p_rc, 1e-12));
  EXPECT_EQ(a.record.step.failed_rc.size(), 2u);

  const int pr = int(std::floor(a.record.step.p_rc.x())), pc = int(std::floor(a.record.step.p_rc.y()));
  EXPECT_TRUE(a.labels.hole_mask.at<uint8_t>(pr, pc)) << "the augmented hole holds the augmented pick";
  EXPECT_EQ(cv::countNonZero(a.labels.hole_mask), cv::countNonZero(s.labels.hole_mask)) << "90 degrees and whole cells are exact";
  // Hole cells (100-111, 50-57) have centre offsets dx in [-65.5, -58.5], dy in [-79.5, -68.5];
  // turned: cols 116 - dy in [184.5, 195.5], rows 180 + dx in [114.5, 121.5]; then shifted.
  EXPECT_EQ(cv::countNonZero(a.labels.hole_mask(cv::Range(114 + 5, 122 + 5), cv::Range(184 - 7, 196 - 7))), 96);
  EXPECT_EQ(cv::countNonZero(a.labels.object_mask != s.labels.object_mask), 0) << "the object half does not move";
  EXPECT_NEAR(a.labels.theta, s.labels.theta - M_PI / 2, 1e-12);

  // The augmented sample is what time reversal gives on the augmented heightmaps and action, and
  // every hole cell still maps onto the same object cells as before.
  const StepLabels again = TimeReversalLabels(a.record.step, ws);
  EXPECT_EQ(cv::countNonZero(again.hole_mask != a.labels.hole_mask), 0);
  ASSERT_EQ(again.correspondences.size(), a.labels.correspondences.size());
  const auto before = ObjectEnds(s.labels), after = ObjectEnds(a.labels);
  ASSERT_EQ(before.size(), after.size());
  for (size_t i = 0; i < before.size(); ++i) {
    EXPECT_NEAR(before[i].first, after[i].first, 1e-9);
    EXPECT_NEAR(before[i].second, after[i].second, 1e-9);
  }
}

TEST(Augment, ZeroTransformIsTheIdentity) {
  const geometry::Workspace ws;
  const StepSample s = SyntheticSample(ws);
  const StepSample a = AugmentKitHalf(s, ws, 0.0, Eigen::Vector2d::Zero());
  for (auto [x, y] : {std::pair{&s.record.step.before, &a.record.step.before}, std::pair{&s.record.step.after, &a.record.step.after}}) {
    EXPECT_EQ(cv::countNonZero(x->gray != y->gray), 0);
    EXPECT_EQ(cv::countNonZero(x->height != y->height), 0);
  }
  EXPECT_EQ(cv::countNonZero(s.record.truth.labels_before != a.record.truth.labels_before), 0);
  EXPECT_TRUE(a.record.step.p_rc.isApprox(s.record.step.p_rc, 1e-12));
  ASSERT_EQ(a.record.step.failed_rc.size(), s.record.step.failed_rc.size());
  for (size_t i = 0; i < s.record.step.failed_rc.size(); ++i) EXPECT_TRUE(a.record.step.failed_rc[i].isApprox(s.record.step.failed_rc[i], 1e-12));
  EXPECT_EQ(a.record.p_W, s.record.p_W);
  ExpectSameLabels(a.labels, s.labels);
}

TEST(Augment, AShiftThatTakesThePickOutOfTheKitHalfIsRejected) {
  const geometry::Workspace ws;
  const StepSample s = SyntheticSample(ws);
  EXPECT_TRUE(Contains(MessageOf([&] { AugmentKitHalf(s, ws, 0.0, Eigen::Vector2d(0, 200)); }),
                       "move the pick (106, 54) out of the kit half to (106, 254)"));
  EXPECT_TRUE(AugmentKitPoint(Eigen::Vector2d(106, 54), ws, 0.0, Eigen::Vector2d(0, 200)).isApprox(Eigen::Vector2d(106, 254)));
}

}  // namespace
}  // namespace form2fit::data
