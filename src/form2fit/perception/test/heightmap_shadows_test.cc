#include "form2fit/perception/heightmap_shadows.h"

#include <cmath>
#include <optional>
#include <utility>

#include <gtest/gtest.h>

#include "form2fit/common/error.h"

namespace form2fit::perception {
namespace {

// A 100 x 100 mm grid of 1 mm cells: a plate 60 mm tall with a pocket (x 30-70 mm, y 20-80 mm)
// down to the table.
constexpr double kCell = 0.001, kPlate = 0.060;
const Eigen::Vector2d kFirstCell(kCell / 2, kCell / 2);

cv::Mat Pocket() {
  cv::Mat h(100, 100, CV_32FC1, cv::Scalar(kPlate));
  h(cv::Rect(30, 20, 40, 60)).setTo(0);
  return h;
}

// Where the shadow of the pocket's wall at x = `wall` ends on the floor, for a viewpoint at
// (vx, vz) beyond it: the last floor point whose line to the viewpoint clears the wall's top
// by the tolerance.
double ShadowEdge(double wall, double vx, double vz) {
  const double top = kPlate + kHeightmapShadowTolerance;
  // (wall - x) * vz / (vx - x) = top  <=>  x = (wall * vz - top * vx) / (vz - top)
  return (wall * vz - top * vx) / (vz - top);
}

// Checks, across the pocket's floor away from its ends, that the cells between the wall nearest
// the viewpoint and that wall's shadow edge are shadowed and the others are not (a cell of slack).
void ExpectWallShadow(const cv::Mat& shadow, double wall, double edge) {
  int shadowed = 0;
  for (int r = 25; r < 75; ++r)  // away from the pocket's ends, whose walls shadow too
    for (int c = 30; c < 70; ++c) {
      const double x = kFirstCell.x() + c * kCell;
      const bool behind = std::abs(x - wall) < std::abs(edge - wall);
      if (std::abs(x - edge) < 1.5 * kCell) continue;
      EXPECT_EQ(shadow.at<uint8_t>(r, c), behind ? 255 : 0) << r << "," << c;
      shadowed += behind;
    }
  EXPECT_GT(shadowed, 50 * 15);
}

TEST(HeightmapShadows, AWallShadowsTheFloorOnTheSideAwayFromTheViewpointAsFarAsItsLineOfSight) {
  const cv::Mat h = Pocket();
  // A projector 0.3 m along +x of a camera 1 m above the pocket, as the structured-light profile.
  const Eigen::Vector3d right(0.05 + 0.30, 0.05, 1.0);
  const cv::Mat shadow = HeightmapShadows(h, kFirstCell, kCell, right);
  const double edge = ShadowEdge(0.070, right.x(), right.z());
  EXPECT_NEAR(0.070 - edge, 0.018, 0.0015);  // about depth x baseline / range
  ExpectWallShadow(shadow, 0.070, edge);
  // The plate's top sees the viewpoint everywhere.
  for (int c = 0; c < 100; ++c) EXPECT_EQ(shadow.at<uint8_t>(5, c), 0);
}

TEST(HeightmapShadows, AViewpointOnTheOtherSideShadowsTheOtherWallAndOneAboveShadowsNothing) {
  const cv::Mat h = Pocket();
  const Eigen::Vector3d left(0.05 - 0.30, 0.05, 1.0);
  // The mirror image of ShadowEdge about x = 50 mm.
  const double edge = 0.100 - ShadowEdge(0.100 - 0.030, 0.100 - left.x(), left.z());
  ExpectWallShadow(HeightmapShadows(h, kFirstCell, kCell, left), 0.030, edge);
  // Straight above the pocket's middle: every floor point's line rises over the floor alone.
  const cv::Mat above = HeightmapShadows(h, kFirstCell, kCell, Eigen::Vector3d(0.05, 0.05, 1.0));
  EXPECT_EQ(cv::countNonZero(above(cv::Rect(30, 20, 40, 60))), 0);
}

TEST(HeightmapShadows, TheSecondViewpointIsTheBaselineAlongTheCamerasX) {
  geometry::RigidTransform X_WC = geometry::RigidTransform::Identity();
  X_WC.linear() << 1, 0, 0, 0, -1, 0, 0, 0, -1;  // looking down, as the cell's overhead camera
  X_WC.translation() = Eigen::Vector3d(0.1, 0.2, 1.0);
  EXPECT_TRUE(SecondViewpoint(X_WC, 0.3).isApprox(Eigen::Vector3d(0.4, 0.2, 1.0)));
  X_WC.linear() << 0, -1, 0, -1, 0, 0, 0, 0, -1;  // turned a quarter: +x of the camera is -y of W
  EXPECT_TRUE(SecondViewpoint(X_WC, 0.3).isApprox(Eigen::Vector3d(0.1, -0.1, 1.0)));
}

TEST(ShadowEnds, AWallsShadowEndsWhereTheFloorItHidesComesBackIntoTheLight) {
  const cv::Mat h = Pocket();
  const Eigen::Vector3d right(0.05 + 0.30, 0.05, 1.0);
  const cv::Mat shadow = HeightmapShadows(h, kFirstCell, kCell, right);
  cv::Mat lit;
  cv::bitwise_not(shadow, lit);
  const double edge = ShadowEdge(0.070, right.x(), right.z());
  int checked = 0;
  for (int c = 30; c < 70; ++c) {
    if (!shadow.at<uint8_t>(50, c)) continue;
    const auto end = ShadowEnds(h, lit, kFirstCell, kCell, right, 0.08).At(50, c);
    ASSERT_TRUE(end) << "col " << c;
    // The floor just beyond the shadow's edge, on the cell's row (the viewpoint is level with it).
    EXPECT_EQ(end->y, 50);
    EXPECT_EQ(h.at<float>(*end), 0.0f) << "col " << c;
    EXPECT_TRUE(lit.at<uint8_t>(*end));
    EXPECT_NEAR(kFirstCell.x() + end->x * kCell, edge, 1.5 * kCell) << "col " << c;
    ++checked;
  }
  EXPECT_GT(checked, 15);
  // Not beyond the reach: the floor's lit edge is 18 mm from the wall.
  EXPECT_FALSE(ShadowEnds(h, lit, kFirstCell, kCell, right, 0.010).At(50, 69));
}

TEST(ShadowEnds, AnOccludersUnreadEdgeIsNotPartOfItsShadow) {
  // A plate 60 mm tall over x >= 40 mm, the table below it; the viewpoint on the plate's side.
  cv::Mat h(100, 100, CV_32FC1, cv::Scalar(0));
  h(cv::Rect(40, 0, 60, 100)).setTo(kPlate);
  const Eigen::Vector3d right(0.05 + 0.30, 0.05, 1.0);
  cv::Mat lit;
  cv::bitwise_not(HeightmapShadows(h, kFirstCell, kCell, right), lit);
  const double edge = ShadowEdge(0.040, right.x(), right.z());
  ASSERT_LT(edge, 0.040 - 0.015);
  // The plate's first three columns unread, as a sensor drops readings at a step.
  lit(cv::Rect(40, 0, 3, 100)).setTo(0);
  for (int c = 41; c <= 42; ++c) EXPECT_FALSE(ShadowEnds(h, lit, kFirstCell, kCell, right, 0.08).At(50, c)) << "col " << c;
  // The table in the shadow still finds the table.
  for (int c = static_cast<int>(std::ceil(edge / kCell)) + 1; c < 40; ++c) {
    const auto end = ShadowEnds(h, lit, kFirstCell, kCell, right, 0.08).At(50, c);
    ASSERT_TRUE(end) << "col " << c;
    EXPECT_EQ(h.at<float>(*end), 0.0f);
  }
  // Straight under the viewpoint there is no away.
  EXPECT_FALSE(ShadowEnds(h, lit, kFirstCell, kCell, Eigen::Vector3d(kFirstCell.x() + 50 * kCell, 0.05, 1.0), 0.08).At(50, 50));
}

// ShadowEnds's result by its definition alone: both walks in half-cell steps to the reach, then
// the shadow test.
std::optional<cv::Point> ShadowEndByDefinition(const cv::Mat& h, const cv::Mat& lit, int r, int c, const Eigen::Vector3d& v, double reach) {
  const Eigen::Vector2d p = kFirstCell + Eigen::Vector2d(c, r) * kCell;
  const Eigen::Vector2d away = p - v.head<2>();
  const double run = away.norm(), step = kCell / 2;
  if (run < step) return std::nullopt;
  const auto first_lit = [&](double sign) -> std::optional<std::pair<cv::Point, double>> {
    for (int k = 1; k * step <= reach + 1e-12; ++k) {
      const Eigen::Vector2d q = (p + sign * away / run * k * step - kFirstCell) / kCell;
      const cv::Point at(static_cast<int>(std::lround(q.x())), static_cast<int>(std::lround(q.y())));
      if (!cv::Rect(0, 0, lit.cols, lit.rows).contains(at)) return std::nullopt;
      if (at != cv::Point(c, r) && lit.at<uint8_t>(at)) return std::pair{at, k * step};
    }
    return std::nullopt;
  };
  const auto far = first_lit(1), near = first_lit(-1);
  if (!far || !near) return std::nullopt;
  const double h_far = h.at<float>(far->first), h_near = h.at<float>(near->first), rise = v.z() - h_far;
  if (!(h_near > h_far) || !(rise > 0)) return std::nullopt;
  if (far->second > (h_near - h_far) * (run + far->second) / rise + step) return std::nullopt;
  return far->first;
}

TEST(ShadowEnds, BoundingAndSkippingTheWalksKeepsEveryEndTheDefinitionGives) {
  // Sparse and dense lit cells at random heights: the walks' bound (the longest shadow the
  // occluder can cast) and their skips (the distance to the nearest lit cell) change no end.
  cv::RNG rng(7);
  int ends = 0, cells = 0;
  for (const double density : {0.003, 0.05, 0.3, 0.9}) {
    cv::Mat h(80, 120, CV_32FC1), lit(80, 120, CV_8UC1);
    rng.fill(h, cv::RNG::UNIFORM, 0.0, 0.08);
    for (int r = 0; r < h.rows; ++r)
      for (int c = 0; c < h.cols; ++c) lit.at<uint8_t>(r, c) = rng.uniform(0.0, 1.0) < density ? 255 : 0;
    for (const Eigen::Vector3d& v : {Eigen::Vector3d(0.4, 0.03, 1.0), Eigen::Vector3d(-0.2, 0.3, 0.5), Eigen::Vector3d(0.06, 0.04, 0.3)}) {
      const ShadowEnds walks(h, lit, kFirstCell, kCell, v, 0.03);
      for (int r = 0; r < h.rows; ++r)
        for (int c = 0; c < h.cols; ++c) {
          if (lit.at<uint8_t>(r, c)) continue;
          const auto want = ShadowEndByDefinition(h, lit, r, c, v, 0.03);
          ASSERT_EQ(walks.At(r, c), want) << "density " << density << ", viewpoint " << v.transpose() << ", cell " << r << "," << c;
          ends += want.has_value();
          ++cells;
        }
    }
  }
  EXPECT_GT(ends, cells / 20);  // the comparison saw shadows' ends, not only their absence
}

TEST(HeightmapShadows, OtherImageTypesAndCellsAreErrors) {
  EXPECT_THROW(HeightmapShadows(cv::Mat(4, 4, CV_8UC1), kFirstCell, kCell, Eigen::Vector3d(1, 0, 1)), InputError);
  EXPECT_THROW(HeightmapShadows(Pocket(), kFirstCell, 0, Eigen::Vector3d(1, 0, 1)), InputError);
  const cv::Mat lit(100, 100, CV_8UC1, cv::Scalar(255));
  EXPECT_THROW(ShadowEnds(cv::Mat(100, 100, CV_8UC1), lit, kFirstCell, kCell, Eigen::Vector3d(1, 0, 1), 0.08), InputError);
  EXPECT_THROW(ShadowEnds(Pocket(), cv::Mat(4, 4, CV_8UC1), kFirstCell, kCell, Eigen::Vector3d(1, 0, 1), 0.08), InputError);
  EXPECT_THROW(ShadowEnds(Pocket(), lit, kFirstCell, kCell, Eigen::Vector3d(1, 0, 1), -1), InputError);
}

}  // namespace
}  // namespace form2fit::perception
