#include "form2fit/perception/heightmap_cues.h"

#include <cmath>

#include <gtest/gtest.h>

namespace form2fit::perception {
namespace {

/// A kit half of `ws` with axis-aligned boxes (W metres) raised to their heights.
struct KitHalfBuilder {
  geometry::Workspace ws;
  Heightmap half;
  explicit KitHalfBuilder(const geometry::Workspace& w = geometry::Workspace()) : ws(w) {
    half.gray = cv::Mat::zeros(ws.rows(), ws.half_cols(), CV_8UC1);
    half.height = cv::Mat::zeros(ws.rows(), ws.half_cols(), CV_32FC1);
  }
  void Box(double cx, double cy, double w, double h, double height) {
    for (int r = 0; r < half.rows(); ++r)
      for (int c = 0; c < half.cols(); ++c) {
        const geometry::Point2 p = ws.CellCenter(r, c);
        if (std::abs(p.x() - cx) < w / 2 && std::abs(p.y() - cy) < h / 2) half.height.at<float>(r, c) = static_cast<float>(height);
      }
  }
  uint8_t At(const cv::Mat& m, double x, double y) const {
    const Eigen::Vector2d rc = ws.CellOf({x, y});
    return m.at<uint8_t>(static_cast<int>(rc.x()), static_cast<int>(rc.y()));
  }
};

TEST(KitTop, IsThePlatesEdgeNotTheObjectsStandingInIt) {
  KitHalfBuilder kit;
  kit.Box(-0.23, 0, 0.16, 0.12, 0.020);
  // Objects seated in the kit, standing 15 mm proud, over a third of its area.
  for (double x : {-0.27, -0.23, -0.19}) kit.Box(x, 0, 0.03, 0.09, 0.035);
  EXPECT_NEAR(KitTopHeight(kit.half), 0.020, 1e-6);
  EXPECT_TRUE(std::isnan(KitTopHeight(KitHalfBuilder().half)));
  // Recessed cells: below the top by 3 mm; neither the tall objects nor the plate are.
  kit.Box(-0.29, 0.05, 0.01, 0.01, 0.010);
  const cv::Mat recessed = RecessedCells(kit.half, 0.003);
  EXPECT_EQ(kit.At(recessed, -0.23, 0.0), 0);
  EXPECT_EQ(kit.At(recessed, -0.23, 0.055), 0);
  EXPECT_EQ(kit.At(recessed, -0.29, 0.05), 255);
}

// A cup of 4 mm radius seals on a flat top but not across the box's 20 mm edge, nor closer to it
// than its radius; on 3 mm cells the same radius is one cell, so a cell 3 mm in is flat there.
TEST(FlatCells, AreWhereTheWholeDiscIsFlatOnAnyGrid) {
  for (const double pixel : {0.002, 0.003}) {
    SCOPED_TRACE(pixel);
    KitHalfBuilder kit{geometry::Workspace(geometry::WorkspaceAtPixelSize(pixel))};
    kit.Box(-0.2, 0, 0.06, 0.06, 0.020);
    const cv::Mat flat = FlatCells(kit.half.height, 0.004, pixel, 0.002, 0.005);
    EXPECT_EQ(kit.At(flat, -0.2, 0), 255);
    EXPECT_EQ(kit.At(flat, -0.2 + 0.030 - 0.5 * pixel, 0), 0);  // the edge cell
    EXPECT_EQ(kit.At(flat, -0.35, 0.1), 0);                     // the table: below min_height
    EXPECT_EQ(kit.At(FlatCells(kit.half.height, 0.004, pixel, 0.002), -0.35, 0.1), 255);
  }
  KitHalfBuilder coarse{geometry::Workspace(geometry::WorkspaceAtPixelSize(0.003))};
  coarse.Box(-0.2, 0, 0.06, 0.06, 0.020);
  // The cell next to the edge cell (centre 4.5 mm in): one cell of radius reaches only the box;
  // two cells, as a fixed window would take, would reach the table.
  EXPECT_EQ(coarse.At(FlatCells(coarse.half.height, 0.004, 0.003, 0.002, 0.005), -0.2 + 0.030 - 0.0045, 0), 255);
  // The rule is a disc, not a square: a spike two cells off in x and in y (a corner of the 5 x 5
  // square, outside the disc of 2 cells) leaves the cell flat.
  KitHalfBuilder fine;
  fine.Box(-0.2, 0, 0.06, 0.06, 0.020);
  fine.Box(-0.195, 0.005, 0.002, 0.002, 0.030);  // the one cell centred there
  EXPECT_EQ(fine.At(FlatCells(fine.half.height, 0.004, 0.002, 0.002), -0.2, 0), 255);
}

TEST(Footprint, IsTheMaskCellsCentresOnTheFullGrid) {
  const geometry::Workspace ws;
  cv::Mat mask = cv::Mat::zeros(ws.rows(), ws.half_cols(), CV_8UC1);
  mask.at<uint8_t>(10, 20) = mask.at<uint8_t>(11, 20) = 255;
  const std::vector<Eigen::Vector2d> points = FootprintOf(mask, ws, ws.half_cols());
  ASSERT_EQ(points.size(), 2u);
  EXPECT_TRUE(points[0].isApprox(ws.CellCenter(10, 20 + ws.half_cols())));
  EXPECT_TRUE(points[1].isApprox(ws.CellCenter(11, 20 + ws.half_cols())));
  EXPECT_GT(points[0].x(), 0);  // the object half
}

TEST(RaisedRegions, AreTheConnectedRaisedCellsAndTheOneUnderACellIsItsOwn) {
  cv::Mat height = cv::Mat::zeros(20, 30, CV_32FC1);
  height(cv::Rect(2, 2, 5, 4)) = 0.02;    // one object
  height(cv::Rect(7, 6, 2, 2)) = 0.01;    // touching it at a corner: the same region (8-connected)
  height(cv::Rect(20, 10, 6, 6)) = 0.03;  // another
  height.at<float>(15, 2) = 0.002;        // below the threshold: not raised
  const cv::Mat labels = RaisedRegions(height, 0.003);
  ASSERT_EQ(labels.type(), CV_32SC1);
  double max_label = 0;
  cv::minMaxLoc(labels, nullptr, &max_label);
  EXPECT_EQ(max_label, 2);
  EXPECT_EQ(labels.at<int32_t>(3, 3), labels.at<int32_t>(7, 8));
  EXPECT_NE(labels.at<int32_t>(3, 3), labels.at<int32_t>(12, 22));
  EXPECT_EQ(labels.at<int32_t>(15, 2), 0);
  const cv::Mat first = RaisedRegionAt(height, 3, 3, 0.003);
  ASSERT_EQ(first.type(), CV_8UC1);
  EXPECT_EQ(cv::countNonZero(first), 5 * 4 + 2 * 2);
  EXPECT_EQ(first.at<uint8_t>(12, 22), 0);
  EXPECT_EQ(cv::countNonZero(RaisedRegionAt(height, 12, 22, 0.003)), 36);
  EXPECT_TRUE(RaisedRegionAt(height, 15, 2, 0.003).empty());   // the table
  EXPECT_TRUE(RaisedRegionAt(height, -1, 3, 0.003).empty());   // off the image
  EXPECT_TRUE(RaisedRegionAt(height, 3, 30, 0.003).empty());
}

}  // namespace
}  // namespace form2fit::perception
