#include "form2fit/perception/change_mask.h"

#include <gtest/gtest.h>

#include "form2fit/common/error.h"

namespace form2fit::perception {
namespace {

Heightmap Flat(int rows, int cols, float h) {
  Heightmap hm;
  hm.height = cv::Mat(rows, cols, CV_32FC1, cv::Scalar(h));
  hm.gray = cv::Mat::zeros(rows, cols, CV_8UC1);
  return hm;
}

TEST(ChangeMask, KnownSyntheticChangeIsFoundExactlyDespiteNoise) {
  Heightmap before = Flat(60, 80, 0.01f), after = Flat(60, 80, 0.01f);
  before.height(cv::Range(10, 30), cv::Range(20, 30)).setTo(0.03f);  // a 20 x 10 object, removed
  after.height.at<float>(50, 70) = 0.02f;                               // a 1-cell speck (dropout fill, noise)
  before.height.at<float>(5, 5) = 0.012f;                               // a 2 mm change: below the threshold
  const cv::Mat removed = ChangeMask(before, after, Change::kRemoved);
  cv::Mat expected = cv::Mat::zeros(60, 80, CV_8UC1);
  expected(cv::Range(10, 30), cv::Range(20, 30)).setTo(255);
  EXPECT_EQ(cv::countNonZero(removed != expected), 0);
  EXPECT_DOUBLE_EQ(MaskIoU(removed, expected), 1.0);
  const cv::Mat added = ChangeMask(before, after, Change::kAdded);
  EXPECT_EQ(cv::countNonZero(added), 0) << "the one-cell speck is noise";
}

TEST(ChangeMask, SeedKeepsOnlyThePieceItTouches) {
  Heightmap before = Flat(60, 80, 0.0f), after = Flat(60, 80, 0.0f);
  after.height(cv::Range(5, 15), cv::Range(5, 15)).setTo(0.02f);
  after.height(cv::Range(40, 50), cv::Range(60, 70)).setTo(0.02f);
  const cv::Mat a = ChangeMask(before, after, Change::kAdded, {}, Eigen::Vector2i(45, 65));
  EXPECT_EQ(cv::countNonZero(a(cv::Range(40, 50), cv::Range(60, 70))), cv::countNonZero(a));
  EXPECT_GT(cv::countNonZero(a), 90);
  // A seed just off the piece still finds it; one far from any change gives an empty mask.
  EXPECT_GT(cv::countNonZero(ChangeMask(before, after, Change::kAdded, {}, Eigen::Vector2i(17, 10))), 90);
  EXPECT_EQ(cv::countNonZero(ChangeMask(before, after, Change::kAdded, {}, Eigen::Vector2i(30, 30))), 0);
}

TEST(ChangeMask, MismatchedHeightmapsAreRejected) {
  try {
    ChangeMask(Flat(10, 10, 0), Flat(10, 12, 0), Change::kAdded);
    FAIL();
  } catch (const InputError& e) {
    EXPECT_EQ(std::string(e.what()), "ChangeMask: heightmaps differ: 10x10 vs 10x12 (both must be 32-bit float)");
  }
}

}  // namespace
}  // namespace form2fit::perception
