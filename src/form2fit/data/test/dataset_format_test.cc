#include "form2fit/data/dataset_format.h"

#include <gtest/gtest.h>

#include "form2fit/common/error.h"
#include "form2fit/perception/image_io.h"
#include "form2fit/perception/test/test_util.h"

namespace form2fit::data::format {
namespace {

using perception::testing::Contains;
using perception::testing::MessageOf;
using perception::testing::TempDir;
namespace fs = std::filesystem;

TEST(DatasetFormat, FolderNamesParseBackAndNothingElseDoes) {
  EXPECT_EQ(SequenceDirName(12), "seq_000012");
  EXPECT_EQ(StepDirName(3), "step_03");
  EXPECT_EQ(ParseIndexedName(SequenceDirName(12), "seq_", 6), 12);
  EXPECT_EQ(ParseIndexedName("seq_00001", "seq_", 6), std::nullopt);   // too short
  EXPECT_EQ(ParseIndexedName("seq_00001x", "seq_", 6), std::nullopt);  // not a digit
  EXPECT_EQ(ParseIndexedName("step_000001", "seq_", 6), std::nullopt);
}

TEST(DatasetFormat, PointsAndMillimetresRoundTripAndABadOneNamesItsField) {
  const Json j = {{"p", PointJson({106.5, 54.25})}, {"x", MmJson({-0.355, 0.04, 0.02})}, {"bad", {1.0, 2.0, 3.0}}, {"neg", -4}};
  const JsonField root(j, "d/step.json", "");
  EXPECT_EQ(ReadPoint(root.At("p")), Eigen::Vector2d(106.5, 54.25));
  EXPECT_TRUE(ReadMm(root.At("x")).isApprox(Eigen::Vector3d(-0.355, 0.04, 0.02), 1e-12));
  EXPECT_TRUE(Contains(MessageOf([&] { ReadPoint(root.At("bad")); }), "d/step.json: bad"));
  EXPECT_TRUE(Contains(MessageOf([&] { ReadUnsigned(root.At("neg")); }), "non-negative"));
}

// Truth maps keep -1 (no object) and indices up to 65534 through the uint16 PNG; anything else is
// refused before a file is written, and a PNG of another type is refused by name.
TEST(DatasetFormat, TruthMapsRoundTripThroughTheirPng) {
  TempDir tmp("format");
  cv::Mat labels(4, 6, CV_32SC1, cv::Scalar(-1));
  labels.at<int32_t>(1, 2) = 0;
  labels.at<int32_t>(3, 5) = 65534;
  const fs::path path = tmp.path() / "labels.png";
  perception::WritePngFile(path, TruthToPng(labels, "labels_before", 4, 6));
  EXPECT_EQ(cv::countNonZero(ReadTruthPng(path, 4, 6) != labels), 0);
  labels.at<int32_t>(0, 0) = 70000;
  EXPECT_TRUE(Contains(MessageOf([&] { TruthToPng(labels, "labels_before", 4, 6); }), "truth.labels_before"));
  EXPECT_THROW(TruthToPng(labels, "labels_before", 5, 6), InputError);
  perception::WritePngFile(path, cv::Mat::zeros(4, 6, CV_8UC1));
  EXPECT_TRUE(Contains(MessageOf([&] { ReadTruthPng(path, 4, 6); }), path.string() + ": expected a 16-bit"));
}

}  // namespace
}  // namespace form2fit::data::format
