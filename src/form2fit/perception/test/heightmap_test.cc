#include "form2fit/perception/heightmap.h"

#include <unistd.h>
#include <algorithm>
#include <chrono>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <functional>
#include <limits>
#include <random>
#include <string>
#include <utility>
#include <vector>

#include <fmt/format.h>
#include <gtest/gtest.h>

#include <opencv2/imgcodecs.hpp>
#include "form2fit/perception/test/test_util.h"

#include "form2fit/common/error.h"
#include "form2fit/perception/image_io.h"
#include "form2fit/perception/sensor_profile.h"

namespace form2fit::perception {
namespace {

namespace fs = std::filesystem;
using geometry::Point2;
using geometry::RigidTransform;
using geometry::Workspace;
using testing::Contains;
using testing::MessageOf;
using testing::TempDir;

// Depth and heights are float32: about 1e-7 m of rounding at 1 m range.
constexpr double kHeightTol = 1e-6;
// Height PNGs hold heights rounded to 0.1 mm counts: half a count, plus float32 rounding.
constexpr double kHeightFileTol = 0.00005 + 1e-7;

// The default 800x620 camera 1 m above W's origin looking straight down (C's x along W's x, C's y
// along -y). Its footprint on the table (1.0 x 0.775 m) covers the whole default grid
// (0.928 x 0.72 m) at about 1.25 mm per pixel, finer than the 2 mm cells.
RgbdFrame DownLookingFrame(float depth = 0.0f, uint8_t gray = 0) {
  RgbdFrame frame;
  frame.X_WC = RigidTransform::Identity();
  frame.X_WC.linear() = Eigen::Vector3d(1, -1, -1).asDiagonal();
  frame.X_WC.translation() = Eigen::Vector3d(0, 0, 1);
  frame.depth = cv::Mat(frame.camera.height, frame.camera.width, CV_32FC1, cv::Scalar(depth));
  frame.intensity = cv::Mat(frame.camera.height, frame.camera.width, CV_8UC1, cv::Scalar(gray));
  return frame;
}

// Writes the point p_W into the depth image at its nearest pixel. The pixel's own ray is off p_W
// by at most half a pixel (< 0.7 mm on the table), so a point at a cell centre stays in its cell
// (checked) and keeps its height exactly (the camera looks straight down: height is 1 m - depth).
void PutPoint(RgbdFrame& frame, const Eigen::Vector3d& p_W, uint8_t gray) {
  const Eigen::Vector3d p_C = frame.X_WC.inverse() * p_W;
  const Eigen::Vector2d uv = frame.camera.Project(p_C);
  const int u = static_cast<int>(std::lround(uv.x())), v = static_cast<int>(std::lround(uv.y()));
  ASSERT_TRUE(u >= 0 && u < frame.camera.width && v >= 0 && v < frame.camera.height) << p_W.transpose();
  ASSERT_EQ(frame.depth.at<float>(v, u), 0.0f) << "two test points share pixel " << u << "," << v;
  frame.depth.at<float>(v, u) = static_cast<float>(p_C.z());
  frame.intensity.at<uint8_t>(v, u) = gray;
  const Eigen::Vector3d seen_W = frame.X_WC * frame.camera.Unproject(u, v, frame.depth.at<float>(v, u));
  const Workspace ws;
  if (!ws.bounds().Contains(p_W.head<2>())) return;  // outside points only need to stay outside
  const Eigen::Vector2d cell = ws.CellOf(p_W.head<2>()), seen_cell = ws.CellOf(seen_W.head<2>());
  ASSERT_EQ(std::floor(seen_cell.x()), std::floor(cell.x())) << "pixel snapping moved " << p_W.transpose();
  ASSERT_EQ(std::floor(seen_cell.y()), std::floor(cell.y())) << "pixel snapping moved " << p_W.transpose();
}

Eigen::Vector3d AtCellCentre(const Workspace& ws, int row, int col, double height) {
  const Point2 p = ws.CellCenter(row, col);
  return Eigen::Vector3d(p.x(), p.y(), height);
}

// The entry and exit parameters of the ray o_W + t d_W (t >= 0) through the box [lo, hi] (slab
// method); entry > exit when it misses.
std::pair<double, double> Slabs(const Eigen::Vector3d& o_W, const Eigen::Vector3d& d_W, const Eigen::Vector3d& lo,
                                const Eigen::Vector3d& hi) {
  double t_near = 0, t_far = std::numeric_limits<double>::infinity();
  for (int i = 0; i < 3; ++i) {
    double t0 = (lo[i] - o_W[i]) / d_W[i], t1 = (hi[i] - o_W[i]) / d_W[i];
    if (t0 > t1) std::swap(t0, t1);
    t_near = std::max(t_near, t0);
    t_far = std::min(t_far, t1);
  }
  return {t_near, t_far};
}

// Depth of a straight-down frame seeing an axis-aligned box [lo, hi] (W) on the table: each
// pixel's ray is cast against the box (slab method); rays that miss it hit the table (z = 0).
void RenderBox(RgbdFrame& frame, const Eigen::Vector3d& lo, const Eigen::Vector3d& hi, uint8_t box_gray, uint8_t table_gray) {
  const Eigen::Vector3d o_W = frame.X_WC.translation();
  for (int v = 0; v < frame.camera.height; ++v)
    for (int u = 0; u < frame.camera.width; ++u) {
      // Direction with unit depth: the ray parameter is the depth along the optical axis.
      const Eigen::Vector3d d_W = frame.X_WC.linear() * frame.camera.Unproject(u, v, 1.0);
      const auto [t_near, t_far] = Slabs(o_W, d_W, lo, hi);
      const bool hits_box = t_near <= t_far;
      const double table_t = -o_W.z() / d_W.z();
      frame.depth.at<float>(v, u) = static_cast<float>(hits_box ? t_near : table_t);
      frame.intensity.at<uint8_t>(v, u) = hits_box ? box_gray : table_gray;
    }
}

HeightmapOptions Fill(int radius) {
  HeightmapOptions options;
  options.fill_radius = radius;
  return options;
}

int CountNonZeroGray(const Heightmap& hm) { return cv::countNonZero(hm.gray); }

TEST(Heightmap, HasWorkspaceGridSizeAndTypes) {
  const Workspace ws;
  const Heightmap hm = ComputeHeightmap(DownLookingFrame(1.0f, 10), ws);
  EXPECT_EQ(hm.rows(), 360);
  EXPECT_EQ(hm.cols(), 464);
  EXPECT_EQ(hm.gray.type(), CV_8UC1);
  EXPECT_EQ(hm.height.type(), CV_32FC1);
}

TEST(Heightmap, PointsLandInTheirCellsWithTheirHeights) {
  const Workspace ws;
  struct Expected {
    int row, col;
    double height;
    uint8_t gray;
  };
  const std::vector<Expected> points = {
      // The grid's corners (low: a raised point there would be outside the camera's view).
      {0, 0, 0.02, 11}, {359, 463, 0.0, 22}, {180, 232, 0.05, 33}, {100, 50, 0.1, 44}, {200, 300, 0.25, 55},
  };
  RgbdFrame frame = DownLookingFrame();
  for (const Expected& e : points) PutPoint(frame, AtCellCentre(ws, e.row, e.col, e.height), e.gray);
  // Worked by hand: row (-0.0031 + 0.36) / 0.002 = 178.45, col (0.0031 + 0.464) / 0.002 = 233.55.
  PutPoint(frame, Eigen::Vector3d(0.0031, -0.0031, 0.125), 66);

  const Heightmap hm = ComputeHeightmap(frame, ws, Fill(0));
  for (const Expected& e : points) {
    EXPECT_NEAR(hm.height.at<float>(e.row, e.col), e.height, kHeightTol) << e.row << "," << e.col;
    EXPECT_EQ(hm.gray.at<uint8_t>(e.row, e.col), e.gray) << e.row << "," << e.col;
  }
  EXPECT_NEAR(hm.height.at<float>(178, 233), 0.125, kHeightTol);
  EXPECT_EQ(hm.gray.at<uint8_t>(178, 233), 66);
  // Nothing else was seen.
  EXPECT_EQ(CountNonZeroGray(hm), static_cast<int>(points.size()) + 1);
  EXPECT_EQ(cv::countNonZero(hm.height), static_cast<int>(points.size()));  // (359, 463) has height 0
}

TEST(Heightmap, PointsOutsideTheGridAreDropped) {
  const Workspace ws;
  const geometry::Rect2 b = ws.bounds();
  constexpr double kOutside = 0.003;  // beyond the edge by more than the 0.7 mm pixel snapping
  RgbdFrame frame = DownLookingFrame();
  PutPoint(frame, Eigen::Vector3d(b.x_max + kOutside, 0.05, 0.02), 10);
  PutPoint(frame, Eigen::Vector3d(b.x_min - kOutside, -0.05, 0.02), 20);
  PutPoint(frame, Eigen::Vector3d(0.1, b.y_max + kOutside, 0.02), 30);
  PutPoint(frame, Eigen::Vector3d(-0.1, b.y_min - kOutside, 0.02), 40);
  PutPoint(frame, AtCellCentre(ws, 0, 463, 0.02), 50);  // just inside, in the corner
  const Heightmap hm = ComputeHeightmap(frame, ws, Fill(0));
  EXPECT_EQ(CountNonZeroGray(hm), 1);
  EXPECT_EQ(hm.gray.at<uint8_t>(0, 463), 50);
}

TEST(Heightmap, PointsBelowTheTableAreDroppedAndHeightsClipped) {
  const Workspace ws;  // max_height 0.3
  RgbdFrame frame = DownLookingFrame();
  PutPoint(frame, AtCellCentre(ws, 170, 200, -0.01), 10);   // below -5 mm: dropped
  PutPoint(frame, AtCellCentre(ws, 170, 210, -0.003), 20);  // within 5 mm: kept at 0
  PutPoint(frame, AtCellCentre(ws, 170, 220, 0.4), 30);     // above max_height: clipped
  const Heightmap hm = ComputeHeightmap(frame, ws, Fill(0));
  EXPECT_EQ(hm.gray.at<uint8_t>(170, 200), 0);
  EXPECT_EQ(hm.gray.at<uint8_t>(170, 210), 20);
  EXPECT_EQ(hm.height.at<float>(170, 210), 0.0f);
  EXPECT_EQ(hm.gray.at<uint8_t>(170, 220), 30);
  EXPECT_FLOAT_EQ(hm.height.at<float>(170, 220), 0.3f);
  EXPECT_EQ(CountNonZeroGray(hm), 2);
}

TEST(Heightmap, HighestPointInACellWins) {
  const Workspace ws;
  RgbdFrame frame = DownLookingFrame();
  // Several heights over one cell centre project to different pixels off the optical axis. In
  // cell (150, 300) (y < 0) the image row grows with height, so the highest point is read last;
  // in cell (250, 300) (y > 0) it shrinks, so the highest is read first. Both must keep it.
  for (int row : {150, 250}) {
    PutPoint(frame, AtCellCentre(ws, row, 300, 0.02), 50);
    PutPoint(frame, AtCellCentre(ws, row, 300, 0.14), 130);
    PutPoint(frame, AtCellCentre(ws, row, 300, 0.06), 220);
    PutPoint(frame, AtCellCentre(ws, row, 300, 0.1), 120);
  }
  const Heightmap hm = ComputeHeightmap(frame, ws, Fill(0));
  for (int row : {150, 250}) {
    EXPECT_NEAR(hm.height.at<float>(row, 300), 0.14, kHeightTol) << "row " << row;
    EXPECT_EQ(hm.gray.at<uint8_t>(row, 300), 130) << "row " << row;
  }
  EXPECT_EQ(CountNonZeroGray(hm), 2);
}

TEST(Heightmap, TablePlaneGivesZeroHeightInEveryCell) {
  const Workspace ws;
  // Camera 1 m up, every pixel reads 1 m: the table. The footprint covers the grid at a pixel
  // spacing finer than a cell, so with no fill every cell must still be seen.
  const Heightmap hm = ComputeHeightmap(DownLookingFrame(1.0f, 200), ws, Fill(0));
  double max_abs_height = 0;
  for (int r = 0; r < hm.rows(); ++r)
    for (int c = 0; c < hm.cols(); ++c) max_abs_height = std::max(max_abs_height, std::abs(double(hm.height.at<float>(r, c))));
  EXPECT_LT(max_abs_height, kHeightTol);
  EXPECT_EQ(cv::countNonZero(hm.gray != 200), 0) << "some cells were not seen";
}

TEST(Heightmap, BoxUnderTheCameraHasItsHeight) {
  const Workspace ws;
  constexpr double kBoxHeight = 0.05;
  RgbdFrame frame = DownLookingFrame();
  RenderBox(frame, Eigen::Vector3d(-0.05, -0.05, 0), Eigen::Vector3d(0.05, 0.05, kBoxHeight), 200, 100);
  const Heightmap hm = ComputeHeightmap(frame, ws);
  int box_cells = 0, table_cells = 0;
  for (int r = 0; r < hm.rows(); ++r)
    for (int c = 0; c < hm.cols(); ++c) {
      const Point2 p = ws.CellCenter(r, c);
      const double d = std::max(std::abs(p.x()), std::abs(p.y()));
      if (d < 0.05 - ws.pixel_size() / 2 + 1e-9) {  // cell entirely on the box top
        ++box_cells;
        EXPECT_NEAR(hm.height.at<float>(r, c), kBoxHeight, kHeightTol) << r << "," << c;
        EXPECT_EQ(hm.gray.at<uint8_t>(r, c), 200) << r << "," << c;
      } else if (d > 0.07) {  // beyond the occlusion shadow (< 3 mm) plus the fill radius
        ++table_cells;
        EXPECT_NEAR(hm.height.at<float>(r, c), 0.0, kHeightTol) << r << "," << c;
        EXPECT_EQ(hm.gray.at<uint8_t>(r, c), 100) << r << "," << c;
      }
    }
  EXPECT_EQ(box_cells, 50 * 50);
  EXPECT_GT(table_cells, 0);
  EXPECT_EQ(cv::countNonZero(hm.gray == 0), 0) << "the default fill closes the box's occlusion shadow";

  // The box top hides the table out to 0.05 / 0.95 = 0.0526 m on every side, so cells 206 and 257
  // (x in [-0.052, -0.05) and [0.05, 0.052)) see nothing. The default (lowest) fill gives them
  // the table they hide, so the box keeps its size; the highest fill gives them the box.
  const Heightmap unfilled = ComputeHeightmap(frame, ws, Fill(0));
  HeightmapOptions highest = Fill(3);
  highest.fill = HeightmapFill::kHighest;
  const Heightmap envelope = ComputeHeightmap(frame, ws, highest);
  for (int col : {206, 257}) {
    EXPECT_EQ(unfilled.gray.at<uint8_t>(180, col), 0) << "col " << col;
    EXPECT_NEAR(hm.height.at<float>(180, col), 0.0, kHeightTol) << "col " << col;
    EXPECT_EQ(hm.gray.at<uint8_t>(180, col), 100) << "col " << col;
    EXPECT_NEAR(envelope.height.at<float>(180, col), kBoxHeight, kHeightTol) << "col " << col;
    EXPECT_EQ(envelope.gray.at<uint8_t>(180, col), 200) << "col " << col;
  }
}

TEST(Heightmap, OcclusionShadowIsFilledWithNeighbourMaxUpToFillRadius) {
  const Workspace ws;
  // A 10 cm tall box off the optical axis, x in [0.15, 0.25]: its top hides the table for
  // x in (0.25, 0.25 / 0.9 = 0.2778), i.e. columns 357..369 (column c starts at -0.464 + 0.002 c).
  RgbdFrame frame = DownLookingFrame();
  RenderBox(frame, Eigen::Vector3d(0.15, -0.05, 0), Eigen::Vector3d(0.25, 0.05, 0.1), 200, 100);
  constexpr int kRow = 180, kLastBoxCol = 356;

  const Heightmap unfilled = ComputeHeightmap(frame, ws, Fill(0));
  EXPECT_NEAR(unfilled.height.at<float>(kRow, kLastBoxCol), 0.1, kHeightTol);
  for (int c = kLastBoxCol + 1; c <= 368; ++c) EXPECT_EQ(unfilled.gray.at<uint8_t>(kRow, c), 0) << "col " << c;
  EXPECT_EQ(unfilled.gray.at<uint8_t>(kRow, 372), 100);

  const Heightmap filled = ComputeHeightmap(frame, ws, Fill(3));
  // Max fill: the box grows by fill_radius cells into its shadow ...
  for (int c = kLastBoxCol + 1; c <= kLastBoxCol + 3; ++c) {
    EXPECT_NEAR(filled.height.at<float>(kRow, c), 0.1, kHeightTol) << "col " << c;
    EXPECT_EQ(filled.gray.at<uint8_t>(kRow, c), 200) << "col " << c;
  }
  // ... the middle of the wide shadow, more than 3 cells from anything seen, stays empty ...
  EXPECT_EQ(filled.gray.at<uint8_t>(kRow, 363), 0);
  EXPECT_EQ(filled.height.at<float>(kRow, 363), 0.0f);
  // ... and seen cells are unchanged.
  EXPECT_EQ(filled.gray.at<uint8_t>(kRow, 372), 100);
  EXPECT_NEAR(filled.height.at<float>(kRow, 372), 0.0, kHeightTol);
}

TEST(Heightmap, DropoutInsideAFlatRegionIsFilled) {
  const Workspace ws;
  constexpr double kPlaneHeight = 0.04;
  RgbdFrame frame = DownLookingFrame(static_cast<float>(1.0 - kPlaneHeight), 150);
  // A 6 x 6 pixel dropout (about 7 x 7 mm on the plane) and a sparse dropout pattern elsewhere.
  frame.depth(cv::Rect(300, 200, 6, 6)).setTo(0.0f);
  for (int v = 400; v < 500; v += 3)
    for (int u = 500; u < 600; u += 2) frame.depth.at<float>(v, u) = 0.0f;

  const Heightmap unfilled = ComputeHeightmap(frame, ws, Fill(0));
  ASSERT_GT(cv::countNonZero(unfilled.gray == 0), 0) << "the dropout must leave holes to fill";

  const Heightmap filled = ComputeHeightmap(frame, ws);
  EXPECT_EQ(cv::countNonZero(filled.gray != 150), 0);
  double max_error = 0;
  for (int r = 0; r < filled.rows(); ++r)
    for (int c = 0; c < filled.cols(); ++c) max_error = std::max(max_error, std::abs(filled.height.at<float>(r, c) - kPlaneHeight));
  EXPECT_LT(max_error, kHeightTol);
}

// The fill against its definition, on random heights with holes everywhere: each empty cell
// takes the lowest (or highest) of the cells seen within fill_radius (Chebyshev), the first in
// row-major order among equals, with that cell's gray; filled cells feed nothing.
TEST(Heightmap, FillEqualsTheWindowExtremeOfSeenCellsComputedDirectly) {
  const Workspace ws;
  RgbdFrame frame = DownLookingFrame();
  std::mt19937 gen(5);
  std::uniform_real_distribution<float> depth(0.95f, 1.0f);
  std::uniform_int_distribution<int> gray(1, 255), keep(0, 99);
  for (int v = 0; v < frame.depth.rows; ++v)
    for (int u = 0; u < frame.depth.cols; ++u) {
      frame.depth.at<float>(v, u) = keep(gen) < 40 ? 0.0f : depth(gen);  // 60% dropout: many holes
      frame.intensity.at<uint8_t>(v, u) = static_cast<uint8_t>(gray(gen));
    }
  // Coarse heights make ties (gray decides which of equals won).
  for (int v = 0; v < frame.depth.rows; v += 7)
    for (int u = 0; u < frame.depth.cols; ++u)
      if (frame.depth.at<float>(v, u) > 0) frame.depth.at<float>(v, u) = 0.97f;
  const Heightmap seen = ComputeHeightmap(frame, ws, Fill(0));  // gray 0: no point reached the cell
  ASSERT_GT(cv::countNonZero(seen.gray == 0), 1000) << "the frame must leave many holes";
  constexpr int kRadius = 2;
  for (const HeightmapFill fill : {HeightmapFill::kLowest, HeightmapFill::kHighest}) {
    HeightmapOptions options = Fill(kRadius);
    options.fill = fill;
    const Heightmap hm = ComputeHeightmap(frame, ws, options);
    int checked = 0;
    for (int r = 0; r < hm.rows(); ++r)
      for (int c = 0; c < hm.cols(); ++c) {
        if (seen.gray.at<uint8_t>(r, c) != 0) {
          ASSERT_EQ(hm.height.at<float>(r, c), seen.height.at<float>(r, c)) << "a seen cell keeps its height";
          continue;
        }
        bool any = false;
        float best = 0;
        uint8_t best_gray = 0;
        for (int j = std::max(0, r - kRadius); j <= std::min(hm.rows() - 1, r + kRadius); ++j)
          for (int i = std::max(0, c - kRadius); i <= std::min(hm.cols() - 1, c + kRadius); ++i) {
            if (seen.gray.at<uint8_t>(j, i) == 0) continue;
            const float h = seen.height.at<float>(j, i);
            if (!any || (fill == HeightmapFill::kLowest ? h < best : h > best)) best = h, best_gray = seen.gray.at<uint8_t>(j, i);
            any = true;
          }
        ASSERT_EQ(hm.height.at<float>(r, c), best) << r << "," << c;
        ASSERT_EQ(hm.gray.at<uint8_t>(r, c), best_gray) << r << "," << c;
        ++checked;
      }
    EXPECT_GT(checked, 1000);
  }
}

TEST(Heightmap, FillReachesFillRadiusAndDoesNotCascade) {
  const Workspace ws;
  RgbdFrame frame = DownLookingFrame();
  PutPoint(frame, AtCellCentre(ws, 100, 100, 0.03), 90);
  const Heightmap hm = ComputeHeightmap(frame, ws, Fill(2));
  // Exactly the 5 x 5 square around the one seen cell: filled cells feed no further cells.
  EXPECT_EQ(CountNonZeroGray(hm), 25);
  for (int r = 98; r <= 102; ++r)
    for (int c = 98; c <= 102; ++c) {
      EXPECT_EQ(hm.gray.at<uint8_t>(r, c), 90) << r << "," << c;
      EXPECT_NEAR(hm.height.at<float>(r, c), 0.03, kHeightTol) << r << "," << c;
    }
}

TEST(Heightmap, FollowsTheCameraPose) {
  // A tilted, shifted camera: pixel (250, 400) sees a point 7 cm above the table; that point must
  // land in the cell below it, with its height.
  const Workspace ws;
  constexpr double kPointHeight = 0.07;
  RgbdFrame frame = DownLookingFrame();
  frame.X_WC.linear() = Eigen::AngleAxisd(0.3, Eigen::Vector3d::UnitX()).toRotationMatrix() *
                        Eigen::AngleAxisd(-0.2, Eigen::Vector3d::UnitY()).toRotationMatrix() * frame.X_WC.linear();
  frame.X_WC.translation() = Eigen::Vector3d(-0.1, 0.0, 0.9);
  constexpr int kU = 250, kV = 400;
  const Eigen::Vector3d ray_W = frame.X_WC.linear() * frame.camera.Unproject(kU, kV, 1.0);
  const float depth = static_cast<float>((kPointHeight - frame.X_WC.translation().z()) / ray_W.z());
  frame.depth.at<float>(kV, kU) = depth;
  frame.intensity.at<uint8_t>(kV, kU) = 77;
  const Eigen::Vector3d p_W = frame.X_WC * frame.camera.Unproject(kU, kV, depth);
  ASSERT_NEAR(p_W.z(), kPointHeight, kHeightTol);
  ASSERT_TRUE(ws.bounds().Contains(p_W.head<2>())) << p_W.transpose();
  const Eigen::Vector2d cell = ws.CellOf(p_W.head<2>());
  const int row = static_cast<int>(std::floor(cell.x())), col = static_cast<int>(std::floor(cell.y()));
  // Well away from the grid's centre, so a frame mix-up (e.g. ignoring the pose) would miss it.
  EXPECT_GT(std::abs(p_W.x()) + std::abs(p_W.y()), 0.1);

  const Heightmap hm = ComputeHeightmap(frame, ws, Fill(0));
  EXPECT_EQ(CountNonZeroGray(hm), 1);
  EXPECT_EQ(hm.gray.at<uint8_t>(row, col), 77);
  EXPECT_NEAR(hm.height.at<float>(row, col), kPointHeight, kHeightTol);
}

TEST(Heightmap, RejectsNaNDepthNamingTheField) {
  RgbdFrame frame = DownLookingFrame(1.0f);
  frame.depth.at<float>(10, 20) = std::numeric_limits<float>::quiet_NaN();
  const std::string message = MessageOf([&] { ComputeHeightmap(frame, Workspace()); });
  EXPECT_TRUE(Contains(message, "depth: 1 pixel(s) are NaN, infinite or negative (first at u=20, v=10: nan)"));
}

// Depth of a straight-down frame seeing a plate [lo, hi] (W) on the table with a pocket
// [pocket_lo, pocket_hi] (x, y) cut from its top down to `floor`: each pixel's ray is cast against
// the plate's box and, where it enters the pocket's opening, followed inside the pocket to its
// floor or the wall it meets. Gray: 200 on the plate, 150 on the pocket's floor and walls, 100
// on the table.
void RenderPocket(RgbdFrame& frame, const Eigen::Vector3d& lo, const Eigen::Vector3d& hi, const Eigen::Vector2d& pocket_lo,
                  const Eigen::Vector2d& pocket_hi, double floor) {
  const Eigen::Vector3d o_W = frame.X_WC.translation();
  const Eigen::Vector3d pocket_a(pocket_lo.x(), pocket_lo.y(), floor), pocket_b(pocket_hi.x(), pocket_hi.y(), hi.z());
  for (int v = 0; v < frame.camera.height; ++v)
    for (int u = 0; u < frame.camera.width; ++u) {
      const Eigen::Vector3d d_W = frame.X_WC.linear() * frame.camera.Unproject(u, v, 1.0);
      double t = -o_W.z() / d_W.z();  // the table
      uint8_t gray = 100;
      const auto [p_near, p_far] = Slabs(o_W, d_W, lo, hi);
      if (p_near <= p_far) {
        t = p_near, gray = 200;
        const Eigen::Vector3d at = o_W + t * d_W;
        const bool opening =
            at.z() > hi.z() - 1e-9 && at.x() > pocket_lo.x() && at.x() < pocket_hi.x() && at.y() > pocket_lo.y() && at.y() < pocket_hi.y();
        if (opening) t = Slabs(o_W, d_W, pocket_a, pocket_b).second, gray = 150;  // the pocket's floor or a wall
      }
      frame.depth.at<float>(v, u) = static_cast<float>(t);
      frame.intensity.at<uint8_t>(v, u) = gray;
    }
}

TEST(Heightmap, AProjectorsShadowInADeepPocketTakesTheFloorItHides) {
  const Workspace ws;
  // A plate 65 mm tall on the kit half with a pocket 60 mm deep, x in [-0.29, -0.21]: a
  // projector 0.3 m along the camera's +x (the structured-light profile, its other errors off)
  // cannot see the floor for about 33 mm beside the pocket's +x wall (depth x (0.3 + 0.21) / 1 m).
  RgbdFrame frame = DownLookingFrame();
  constexpr double kTop = 0.065, kFloor = 0.005;
  RenderPocket(frame, Eigen::Vector3d(-0.35, -0.08, 0), Eigen::Vector3d(-0.15, 0.08, kTop), Eigen::Vector2d(-0.29, -0.03),
               Eigen::Vector2d(-0.21, 0.03), kFloor);
  SensorProfile projector;
  projector.name = "projector";
  projector.baseline = 0.3;
  Rng rng(1);
  ApplySensorErrors(projector, frame, rng);
  frame.sensor = projector;
  constexpr int kRow = 180;
  const int wall = static_cast<int>(std::floor(ws.CellOf(Point2(-0.21, 0.0)).y()));  // the first plate column past the pocket

  const Heightmap unfilled = ComputeHeightmap(frame, ws, Fill(0));
  int dark = 0;
  while (dark < 40 && unfilled.gray.at<uint8_t>(kRow, wall - 1 - dark) == 0) ++dark;
  ASSERT_GT(dark, 12) << "the projector must hide more of the floor than the fill window reaches";
  ASSERT_LT(dark, 20);

  // Without the shadow's far end: the wall's top fills the cells beside it, nothing the middle.
  HeightmapOptions window_only;
  window_only.shadow_reach = 0;
  const Heightmap window = ComputeHeightmap(frame, ws, window_only);
  EXPECT_NEAR(window.height.at<float>(kRow, wall - 1), kTop, 1e-3);
  EXPECT_EQ(window.height.at<float>(kRow, wall - dark / 2 - 1), 0.0f);

  // The default: every hidden floor cell has the floor's height and gray.
  const Heightmap filled = ComputeHeightmap(frame, ws);
  for (int c = wall - dark; c < wall; ++c) {
    EXPECT_NEAR(filled.height.at<float>(kRow, c), kFloor, 1e-3) << "col " << c;
    EXPECT_EQ(filled.gray.at<uint8_t>(kRow, c), 150) << "col " << c;
  }
  // A frame of a sensor without a second viewpoint fills as before.
  frame.sensor.reset();
  const Heightmap undeclared = ComputeHeightmap(frame, ws);
  EXPECT_EQ(cv::countNonZero(undeclared.height != window.height), 0);
}

TEST(Heightmap, RejectsAFillRadiusOrFlyingPixelStepOutOfRange) {
  EXPECT_TRUE(Contains(MessageOf([&] { ComputeHeightmap(DownLookingFrame(1.0f), Workspace(), Fill(-1)); }),
                       "--fill-radius: must be in [0, 20], got -1"));
  EXPECT_TRUE(Contains(MessageOf([&] { ComputeHeightmap(DownLookingFrame(1.0f), Workspace(), Fill(21)); }), "got 21"));
  HeightmapOptions o;
  o.flying_pixel_step = 0.005;  // not above 4 x the 2 mm tolerance
  EXPECT_TRUE(Contains(MessageOf([&] { o.Validate(); }), "--flying-pixel-step-mm: must be 0 (off) or in (8, 1000], got 5"));
  o.flying_pixel_step = 0;
  EXPECT_NO_THROW(o.Validate());
  o.shadow_reach = -0.001;
  EXPECT_TRUE(Contains(MessageOf([&] { o.Validate(); }), "--shadow-reach-mm: must be in [0, 500], got -1"));
}

// Flying pixels on one image row of a 9 x 40 depth image (metres), every row alike, so that the
// row's pattern alone decides (the columns are flat).
cv::Mat RowImage(const std::vector<float>& row) {
  cv::Mat depth(9, static_cast<int>(row.size()), CV_32FC1);
  for (int v = 0; v < depth.rows; ++v)
    for (int u = 0; u < depth.cols; ++u) depth.at<float>(v, u) = row[u];
  return depth;
}

// The flagged columns of the middle row.
std::vector<int> FlaggedColumns(const cv::Mat& depth) {
  const cv::Mat flags = FlyingPixels(depth, HeightmapOptions{}.flying_pixel_step, HeightmapOptions{}.flying_pixel_tolerance);
  std::vector<int> out;
  for (int u = 0; u < flags.cols; ++u)
    if (flags.at<uint8_t>(depth.rows / 2, u)) out.push_back(u);
  return out;
}

// A flat row at `near` for columns < `edge` and at `far` from it on, with depth noise (0 stays 0).
std::vector<float> StepRow(float near, float far, int edge, uint32_t seed, int n = 40) {
  std::mt19937 rng(seed);
  std::normal_distribution<float> noise(0.0f, 0.00035f);  // structured-light's 1 sigma at 1 m
  std::vector<float> row(n);
  for (int u = 0; u < n; ++u) {
    const float z = u < edge ? near : far;
    row[u] = z > 0 ? z + noise(rng) : 0.0f;  // 0: no reading
  }
  return row;
}

TEST(FlyingPixels, FlagsAReadingBetweenTheTwoSidesOfAStepAndKeepsTheSurfaces) {
  // A 60 mm rim (0.93 m) above a cavity floor (0.99 m), as at the deodorants' holes.
  for (uint32_t seed = 0; seed < 20; ++seed) {
    std::vector<float> row = StepRow(0.93f, 0.99f, 20, seed);
    EXPECT_TRUE(FlaggedColumns(RowImage(row)).empty()) << "a clean step, seed " << seed;
    row[19] = 0.95f;  // the rim's last pixel reads a third of the way down
    EXPECT_EQ(FlaggedColumns(RowImage(row)), std::vector<int>({19})) << "seed " << seed;
    row[20] = 0.97f;  // and its neighbour across the step flies too
    EXPECT_EQ(FlaggedColumns(RowImage(row)), std::vector<int>({19, 20})) << "seed " << seed;
  }
}

TEST(FlyingPixels, FlagsAReadingOffItsSurfaceBesideAShadow) {
  std::vector<float> row = StepRow(0.93f, 0.0f, 20, 1);  // no reading from column 20 on (a shadow)
  EXPECT_TRUE(FlaggedColumns(RowImage(row)).empty()) << "the rim's edge at the shadow is on its own level";
  row[19] = 0.945f;  // 15 mm below the rim: what the shadowed floor mixed in
  EXPECT_EQ(FlaggedColumns(RowImage(row)), std::vector<int>({19}));
}

TEST(FlyingPixels, KeepsRampsRidgesAndNoise) {
  // A 70 degree wall seen from above: 4 mm deeper per pixel, 15 pixels (60 mm) between flats.
  std::vector<float> ramp(40);
  for (int u = 0; u < 40; ++u) ramp[u] = 0.93f + 0.004f * std::clamp(u - 12, 0, 15);
  EXPECT_TRUE(FlaggedColumns(RowImage(ramp)).empty());
  // A one-pixel ridge 30 mm above a flat floor (a thin part's edge): not between its sides.
  std::vector<float> ridge = StepRow(0.97f, 0.97f, 0, 2);
  ridge[20] = 0.94f;
  EXPECT_TRUE(FlaggedColumns(RowImage(ridge)).empty());
  // Noise three times structured-light's on a plane.
  std::mt19937 rng(3);
  std::normal_distribution<float> noise(0.0f, 0.001f);
  cv::Mat plane(60, 80, CV_32FC1);
  for (int v = 0; v < plane.rows; ++v)
    for (int u = 0; u < plane.cols; ++u) plane.at<float>(v, u) = 0.97f + noise(rng);
  EXPECT_EQ(cv::countNonZero(FlyingPixels(plane, 0.01, 0.002)), 0);
}

TEST(FlyingPixels, RejectsAStepThatDoesNotExceedFourTolerancesNamingBoth) {
  EXPECT_TRUE(Contains(MessageOf([&] { FlyingPixels(cv::Mat::zeros(9, 9, CV_32FC1), 0.008, 0.002); }),
                       "step 0.008 m must exceed 4 x tolerance 0.002 m"));
}

TEST(Heightmap, AFlyingPixelAtAStepDoesNotRaiseTheTableBeyondIt) {
  const Workspace ws;
  // A 10 cm box under the camera; every pixel on its +x edge reads halfway down to the table,
  // as flying pixels do. Their points lie over the table just beyond the box (the rays fan out).
  RgbdFrame frame = DownLookingFrame();
  RenderBox(frame, Eigen::Vector3d(-0.05, -0.05, 0), Eigen::Vector3d(0.05, 0.05, 0.1), 200, 100);
  int flown = 0;
  for (int v = 0; v < frame.depth.rows; ++v)
    for (int u = 1; u + 1 < frame.depth.cols; ++u)
      if (frame.depth.at<float>(v, u) < 0.95f && frame.depth.at<float>(v, u + 1) > 0.95f) {
        frame.depth.at<float>(v, u) = 0.95f;
        ++flown;
        break;
      }
  ASSERT_GT(flown, 50);
  HeightmapOptions keep;
  keep.flying_pixel_step = 0;
  const Heightmap kept = ComputeHeightmap(frame, ws, keep), filtered = ComputeHeightmap(frame, ws);
  // The table cells right of the box (x in [0.05, 0.058), columns 257-260): raised by the flying points when they
  // are kept, at the table's height when they are dropped; the box's top is the same in both.
  const int row = ws.rows() / 2;
  int raised_kept = 0, raised_filtered = 0;
  for (int c = ws.cols() / 2 + 25; c <= ws.cols() / 2 + 28; ++c) {
    for (int r = row - 20; r <= row + 20; ++r) {
      raised_kept += kept.height.at<float>(r, c) > 0.01f;
      raised_filtered += filtered.height.at<float>(r, c) > 0.01f;
    }
  }
  EXPECT_GT(raised_kept, 20) << "the test must put flying points over the table";
  EXPECT_EQ(raised_filtered, 0);
  EXPECT_NEAR(filtered.height.at<float>(row, ws.cols() / 2), 0.1, kHeightTol);
}

// A heightmap whose every cell differs, for split and file tests.
Heightmap PatternHeightmap(const Workspace& ws, uint32_t seed) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<float> height(0.0f, 0.3f);
  Heightmap hm{cv::Mat(ws.rows(), ws.cols(), CV_8UC1), cv::Mat(ws.rows(), ws.cols(), CV_32FC1)};
  for (int r = 0; r < ws.rows(); ++r)
    for (int c = 0; c < ws.cols(); ++c) {
      hm.gray.at<uint8_t>(r, c) = static_cast<uint8_t>(rng() % 256);
      hm.height.at<float>(r, c) = height(rng);
    }
  return hm;
}

TEST(Heightmap, KitAndObjectHalvesAreTheTwo360x232Halves) {
  const Workspace ws;
  const Heightmap full = PatternHeightmap(ws, 7);
  const Heightmap kit = KitHalf(full, ws);
  Heightmap object = ObjectHalf(full, ws);
  ASSERT_EQ(kit.rows(), 360);
  ASSERT_EQ(kit.cols(), 232);
  ASSERT_EQ(object.rows(), 360);
  ASSERT_EQ(object.cols(), 232);
  for (int r = 0; r < 360; ++r)
    for (int c = 0; c < 232; ++c) {
      ASSERT_EQ(kit.gray.at<uint8_t>(r, c), full.gray.at<uint8_t>(r, c));
      ASSERT_EQ(kit.height.at<float>(r, c), full.height.at<float>(r, c));
      ASSERT_EQ(object.gray.at<uint8_t>(r, c), full.gray.at<uint8_t>(r, c + 232));
      ASSERT_EQ(object.height.at<float>(r, c), full.height.at<float>(r, c + 232));
    }
  // Deep copies: writing a half leaves the full map alone.
  const float before = full.height.at<float>(5, 240);
  object.height.at<float>(5, 8) = -1.0f;
  EXPECT_EQ(full.height.at<float>(5, 240), before);
  EXPECT_TRUE(kit.height.isContinuous());
}

TEST(Heightmap, HalvesRejectAHeightmapOfAnotherGrid) {
  const Workspace ws;
  const Heightmap half = KitHalf(PatternHeightmap(ws, 1), ws);
  EXPECT_TRUE(Contains(MessageOf([&] { KitHalf(half, ws); }), "does not match workspace"));
  EXPECT_TRUE(Contains(MessageOf([&] { half.Columns(200, 40); }), "columns [200, 240) outside [0, 232)"));
}

TEST(Heightmap, WriteReadRoundTripWithinHalfATenthOfAMillimetre) {
  TempDir tmp("heightmap_test");
  const Workspace ws;
  const Heightmap hm = PatternHeightmap(ws, 42);
  WriteHeightmap(tmp.path() / "maps", "kit", hm);
  EXPECT_TRUE(fs::exists(tmp.path() / "maps" / "kit_gray.png"));
  EXPECT_TRUE(fs::exists(tmp.path() / "maps" / "kit_depth.png"));
  const Heightmap back = ReadHeightmap(tmp.path() / "maps", "kit");
  ASSERT_EQ(back.gray.type(), CV_8UC1);
  ASSERT_EQ(back.height.type(), CV_32FC1);
  ASSERT_EQ(back.rows(), ws.rows());
  ASSERT_EQ(back.cols(), ws.cols());
  EXPECT_EQ(cv::countNonZero(back.gray != hm.gray), 0);
  double max_error = 0;
  for (int r = 0; r < ws.rows(); ++r)
    for (int c = 0; c < ws.cols(); ++c)
      max_error = std::max(max_error, std::abs(double(back.height.at<float>(r, c)) - hm.height.at<float>(r, c)));
  EXPECT_LE(max_error, kHeightFileTol);
}

TEST(Heightmap, RoundTripKeepsATenthOfAMillimetre) {
  TempDir tmp("heightmap_test");
  const Workspace ws;
  Heightmap hm = PatternHeightmap(ws, 5);
  hm.height.at<float>(10, 20) = 0.01234f;
  WriteHeightmap(tmp.path(), "before", hm);
  const Heightmap back = ReadHeightmap(tmp.path(), "before");
  EXPECT_NEAR(back.height.at<float>(10, 20), 0.01234, kHeightFileTol) << "12.34 mm within 0.05 mm, not 12 mm";
  EXPECT_EQ(ReadPngFile(tmp.path() / "before_depth.png").at<uint16_t>(10, 20), 123);
  const Json unit = ReadJsonFile(tmp.path() / "before_depth.json");
  EXPECT_EQ(unit.at("depth_unit_m").get<double>(), 0.0001);
}

TEST(Heightmap, QuantiseGivesBitForBitWhatTheFilesReadBack) {
  TempDir tmp("heightmap_test");
  const Workspace ws;
  const Heightmap hm = PatternHeightmap(ws, 11);
  WriteHeightmap(tmp.path(), "after", hm);
  const Heightmap back = ReadHeightmap(tmp.path(), "after");
  const Heightmap quantised = QuantiseHeightmap(hm, tmp.path() / "after_depth.png");
  EXPECT_EQ(cv::countNonZero(quantised.height != back.height), 0);
  EXPECT_EQ(cv::countNonZero(quantised.gray != back.gray), 0);
}

TEST(Heightmap, WriteRejectsHeightsBeyondTheUint16Range) {
  TempDir tmp("heightmap_test");
  const Workspace ws;
  Heightmap hm = PatternHeightmap(ws, 2);
  hm.height.at<float>(4, 9) = 7.0f;
  const std::string expected =
      (tmp.path() / "kit_depth.png").string() + ": height at row 4, col 9 is 7 m; a uint16 PNG in 0.1 mm units holds 0 to 6.5535 m";
  EXPECT_EQ(MessageOf([&] { WriteHeightmap(tmp.path(), "kit", hm); }), expected);
  EXPECT_EQ(MessageOf([&] { QuantiseHeightmap(hm, tmp.path() / "kit_depth.png"); }), expected);
}

// A heightmap written with its heights in whole millimetres: a 1 mm PNG and, unless `unit` is
// empty, PREFIX_depth.json declaring it (an older form2fit wrote no such file).
void WriteMillimetreHeightmap(const fs::path& dir, const Json& unit) {
  const Workspace ws;
  WriteHeightmap(dir, "obj", PatternHeightmap(ws, 3));
  ASSERT_TRUE(cv::imwrite((dir / "obj_depth.png").string(), cv::Mat(ws.rows(), ws.cols(), CV_16UC1, cv::Scalar(25))));
  if (unit.is_null())
    fs::remove(dir / "obj_depth.json");
  else
    WriteJsonFile(dir / "obj_depth.json", unit);
}

TEST(Heightmap, ReadWithoutAUnitFileReadsMillimetres) {
  TempDir tmp("heightmap_test");
  WriteMillimetreHeightmap(tmp.path(), Json());
  EXPECT_NEAR(ReadHeightmap(tmp.path(), "obj").height.at<float>(100, 200), 0.025, kHeightFileTol);
  WriteMillimetreHeightmap(tmp.path(), Json::object());  // a unit file without the key
  EXPECT_NEAR(ReadHeightmap(tmp.path(), "obj").height.at<float>(100, 200), 0.025, kHeightFileTol);
}

TEST(Heightmap, ReadHonoursTheUnitItsJsonDeclares) {
  TempDir tmp("heightmap_test");
  WriteMillimetreHeightmap(tmp.path(), {{"depth_unit_m", 0.001}});
  EXPECT_NEAR(ReadHeightmap(tmp.path(), "obj").height.at<float>(100, 200), 0.025, kHeightFileTol);
}

TEST(Heightmap, ReadRejectsABadDepthUnitNamingFileAndField) {
  TempDir tmp("heightmap_test");
  const fs::path unit_path = tmp.path() / "obj_depth.json";
  for (const Json& bad : {Json(-0.001), Json(0), Json("0.001"), Json(nullptr)}) {
    WriteMillimetreHeightmap(tmp.path(), {{"depth_unit_m", bad}});
    EXPECT_EQ(
        MessageOf([&] { ReadHeightmap(tmp.path(), "obj"); }),
        unit_path.string() + ": depth_unit_m: must be a finite number of metres per count > 0 (0.001 for millimetres), got " + bad.dump());
  }
  // JSON has no infinity; a literal too large for a double is a parse error that names the file.
  WriteFileAtomic(unit_path, "{\"depth_unit_m\": 1e999}");
  EXPECT_TRUE(Contains(MessageOf([&] { ReadHeightmap(tmp.path(), "obj"); }), unit_path.string() + ": not valid JSON"));
}

TEST(Heightmap, ReadErrorsNameTheFile) {
  TempDir tmp("heightmap_test");
  const Workspace ws;
  EXPECT_EQ(MessageOf([&] { ReadHeightmap(tmp.path(), "obj"); }), (tmp.path() / "obj_gray.png").string() + ": cannot open file");
  WriteHeightmap(tmp.path(), "obj", PatternHeightmap(ws, 3));
  ASSERT_TRUE(cv::imwrite((tmp.path() / "obj_depth.png").string(), cv::Mat(10, 10, CV_16UC1, cv::Scalar(5))));
  EXPECT_TRUE(Contains(MessageOf([&] { ReadHeightmap(tmp.path(), "obj"); }),
                       (tmp.path() / "obj_depth.png").string() + ": size 10x10 does not match"));
  ASSERT_TRUE(cv::imwrite((tmp.path() / "obj_depth.png").string(), cv::Mat(360, 464, CV_8UC1, cv::Scalar(5))));
  EXPECT_EQ(MessageOf([&] { ReadHeightmap(tmp.path(), "obj"); }),
            (tmp.path() / "obj_depth.png").string() + ": expected 16-bit single channel PNG");
  // Only PNG: other signatures (here GDAL's NITF, which OpenCV would hand to GDAL) are refused
  // before any decoder sees them.
  for (const std::string junk : {"not a png", "NITF02.10 a GDAL format"}) {
    std::ofstream(tmp.path() / "obj_gray.png") << junk;
    EXPECT_EQ(MessageOf([&] { ReadHeightmap(tmp.path(), "obj"); }),
              (tmp.path() / "obj_gray.png").string() + ": not a PNG file (no PNG signature in its first 8 bytes)");
  }
}

}  // namespace
}  // namespace form2fit::perception
