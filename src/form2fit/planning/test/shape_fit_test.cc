#include "form2fit/planning/shape_fit.h"

#include <cmath>
#include <functional>
#include <vector>

#include <gtest/gtest.h>
#include <opencv2/imgproc.hpp>

#include "form2fit/geometry/transform.h"

namespace form2fit::planning {
namespace {

using Outline = std::vector<Eigen::Vector2d>;  ///< metres, object frame.

constexpr double kDeg = M_PI / 180;

Outline Rectangle(double w, double h, double g = 0) {
  w += 2 * g;
  h += 2 * g;
  return {{-w / 2, -h / 2}, {w / 2, -h / 2}, {w / 2, h / 2}, {-w / 2, h / 2}};
}

/// A T grown by g on every side: a bar along x on top (+y) and a stem down -y; not symmetric
/// under a half turn.
Outline Tee(double g = 0) {
  return {{-0.03 - g, 0.01 - g}, {-0.0075 - g, 0.01 - g}, {-0.0075 - g, -0.03 - g}, {0.0075 + g, -0.03 - g},
          {0.0075 + g, 0.01 - g},  {0.03 + g, 0.01 - g},     {0.03 + g, 0.025 + g},     {-0.03 - g, 0.025 + g}};
}

/// A regular hexagon of circumradius 28 mm (the novel hexagon kit's), grown by g on every side.
Outline Hexagon(double g = 0) {
  const double r = 0.028 + g / std::cos(30 * kDeg);
  Outline out;
  for (int k = 0; k < 6; ++k) out.push_back(r * Eigen::Vector2d(std::cos(k * 60 * kDeg), std::sin(k * 60 * kDeg)));
  return out;
}

Outline Place(const Outline& o, double x, double y, double yaw) {
  Outline out;
  for (const auto& p : o) out.push_back(Eigen::Rotation2Dd(yaw) * p + Eigen::Vector2d(x, y));
  return out;
}

/// Cells of the full grid whose centres lie inside the (W) outline, as a mask.
cv::Mat Raster(const Outline& o, const geometry::Workspace& ws) {
  std::vector<cv::Point2f> poly;
  for (const auto& p : o) {
    const Eigen::Vector2d rc = ws.CellOf(p);
    poly.emplace_back(static_cast<float>(rc.y()), static_cast<float>(rc.x()));
  }
  cv::Mat mask = cv::Mat::zeros(ws.rows(), ws.cols(), CV_8UC1);
  for (int r = 0; r < ws.rows(); ++r)
    for (int c = 0; c < ws.cols(); ++c)
      if (cv::pointPolygonTest(poly, cv::Point2f(c + 0.5f, r + 0.5f), false) > 0) mask.at<uint8_t>(r, c) = 255;
  return mask;
}

Outline Rect(double g) { return Rectangle(0.06, 0.03, g); }

struct Cell {
  geometry::Workspace ws;
  perception::Heightmap full;
  Cell() {
    full.gray = cv::Mat::zeros(ws.rows(), ws.cols(), CV_8UC1);
    full.height = cv::Mat::zeros(ws.rows(), ws.cols(), CV_32FC1);
  }
  void Fill(const Outline& o, double height) { full.height.setTo(cv::Scalar(height), Raster(o, ws)); }
  perception::Heightmap Kit() const { return perception::KitHalf(full, ws); }
  std::vector<Eigen::Vector2d> Footprint(const Outline& o) const {
    std::vector<Eigen::Vector2d> out;
    const cv::Mat m = Raster(o, ws);
    for (int r = 0; r < m.rows; ++r)
      for (int c = 0; c < m.cols; ++c)
        if (m.at<uint8_t>(r, c)) out.push_back(ws.CellCenter(r, c));
    return out;
  }
};

// A kit plate (top 20 mm) on the kit half with one hole (floor 10 mm) of `shape` + 1.5 mm at
// (hx, hy, hyaw); the object lies on the object half at (ox, oy, oyaw), picked at its origin.
struct OneHole : Cell {
  double hx = -0.23, hy = 0.01, hyaw = 30 * kDeg, ox = 0.2, oy = -0.05, oyaw = -70 * kDeg;
  Outline shape;
  /// `grown(g)`: the outline grown by g on every side.
  explicit OneHole(const std::function<Outline(double)>& grown) : shape(grown(0)) {
    Fill(Place(Rectangle(0.16, 0.12), -0.23, 0, 0), 0.020);
    Fill(Place(grown(0.0015), hx, hy, hyaw), 0.010);
  }
  std::vector<Eigen::Vector2d> Object() const { return Footprint(Place(shape, ox, oy, oyaw)); }
  Eigen::Vector2d p() const { return {ox, oy}; }
  Eigen::Vector2d q() const { return {hx, hy}; }
  double theta() const { return hyaw - oyaw; }
};

TEST(ShapeFit, NudgesAnOffsetPlanIntoItsHole) {
  const OneHole cell(Rect);
  const ShapeFit f = FitShape(cell.Object(), cell.p(), cell.theta() + 8 * kDeg, cell.q() + Eigen::Vector2d(0.003, -0.002), cell.Kit(), cell.ws);
  ASSERT_TRUE(f.valid);
  EXPECT_FALSE(f.turned);
  EXPECT_NEAR(f.floor, 0.010, 1e-6);
  EXPECT_LT((f.q - cell.q()).norm(), 0.001);
  // The turn's cost stops it short of the clearance's middle, but inside the hole.
  EXPECT_LT(std::abs(geometry::WrapAngle(f.theta - cell.theta())), 2 * kDeg);
  EXPECT_GT(f.score, 0);
  EXPECT_GT(f.score, f.planned_score);
}

TEST(ShapeFit, ARectangleTurnedNinetyDegreesDoesNotFitButTheOtherTurnsFindIt) {
  const OneHole cell(Rect);
  ShapeFitOptions local;
  local.turns = 1;
  const ShapeFit aligned = FitShape(cell.Object(), cell.p(), cell.theta(), cell.q(), cell.Kit(), cell.ws, local);
  const ShapeFit turned = FitShape(cell.Object(), cell.p(), cell.theta() + 90 * kDeg, cell.q(), cell.Kit(), cell.ws, local);
  ASSERT_TRUE(aligned.valid && turned.valid);
  EXPECT_GT(aligned.planned_score, 0);  // every footprint point inside the hole
  EXPECT_LT(turned.planned_score, 0);   // the ends stand on the plate
  // Twelve degrees either way cannot make it fit.
  EXPECT_LT(turned.score, 0);
  EXPECT_GT(std::abs(geometry::WrapAngle(turned.theta - cell.theta())), 60 * kDeg);
  // Trying the other turns (the default) finds one of the two that fit, and the body stays put.
  const ShapeFit found = FitShape(cell.Object(), cell.p(), cell.theta() + 90 * kDeg, cell.q(), cell.Kit(), cell.ws);
  ASSERT_TRUE(found.valid);
  EXPECT_TRUE(found.turned);
  EXPECT_GT(found.score, 0);
  EXPECT_LT(std::abs(std::remainder(found.theta - cell.theta(), M_PI)), 1.5 * kDeg);
  EXPECT_LT((found.q - cell.q()).norm(), 0.001);
}

TEST(ShapeFit, OtherTurnsAreTriedOnlyInAHoleAtLeastTheFootprintsSizeWhenAsked) {
  const OneHole cell(Rect);
  // The hole is the rectangle grown by 1.5 mm: (63 x 33) / (60 x 30) = 1.155 cells per footprint
  // cell, give or take the rasterisation.
  const ShapeFit aligned = FitShape(cell.Object(), cell.p(), cell.theta(), cell.q(), cell.Kit(), cell.ws);
  ASSERT_TRUE(aligned.valid);
  EXPECT_NEAR(aligned.hole_to_footprint, 1.155, 0.08);
  // A plan 90 degrees off: with at least 1.0 asked, the other turns find the fit; with at least
  // 1.3, this hole counts as seen too small and the plan's turn stands.
  ShapeFitOptions gated;
  gated.min_hole = 1.0;
  EXPECT_TRUE(FitShape(cell.Object(), cell.p(), cell.theta() + 90 * kDeg, cell.q(), cell.Kit(), cell.ws, gated).turned);
  gated.min_hole = 1.3;
  const ShapeFit kept = FitShape(cell.Object(), cell.p(), cell.theta() + 90 * kDeg, cell.q(), cell.Kit(), cell.ws, gated);
  ASSERT_TRUE(kept.valid);
  EXPECT_FALSE(kept.turned);
  EXPECT_GT(std::abs(geometry::WrapAngle(kept.theta - cell.theta())), 60 * kDeg);
  // A small object in the same hole: many hole cells per footprint cell.
  const std::vector<Eigen::Vector2d> small = cell.Footprint(Place(Rectangle(0.02, 0.01), cell.ox, cell.oy, cell.oyaw));
  const ShapeFit wide = FitShape(small, cell.p(), cell.theta(), cell.q(), cell.Kit(), cell.ws);
  ASSERT_TRUE(wide.valid);
  EXPECT_GT(wide.hole_to_footprint, 8);
}

TEST(ShapeFit, AHoleMuchWiderThanTheFootprintKeepsThePlansTurn) {
  // A hole 50 x 100 mm and a 60 x 30 mm footprint planned along its short side: its ends stand on
  // the rim, while turned a quarter it would lie deep inside. The hole holds 2.8 footprints, more
  // than max_hole: a turned footprint finds room anywhere in such a cavity (the deodorants' upper
  // layer), so the plan's turn stands; without the bound the fit turns it.
  Cell cell;
  cell.Fill(Place(Rectangle(0.16, 0.12), -0.23, 0, 0), 0.020);
  cell.Fill(Place(Rectangle(0.05, 0.10), -0.23, 0, 0), 0.010);
  const std::vector<Eigen::Vector2d> object = cell.Footprint(Place(Rect(0), 0.2, 0, 0));
  const Eigen::Vector2d p(0.2, 0), q(-0.23, 0);
  const ShapeFit kept = FitShape(object, p, 0, q, cell.Kit(), cell.ws);
  ASSERT_TRUE(kept.valid);
  EXPECT_GT(kept.hole_to_footprint, ShapeFitOptions{}.max_hole);
  EXPECT_NEAR(kept.hole_to_footprint, 2.78, 0.15);
  EXPECT_FALSE(kept.turned);
  EXPECT_LT(std::abs(geometry::WrapAngle(kept.theta)), 20 * kDeg);  // refined near the plan's turn, not a quarter off
  ShapeFitOptions unbounded;
  unbounded.max_hole = 0;
  const ShapeFit turned = FitShape(object, p, 0, q, cell.Kit(), cell.ws, unbounded);
  ASSERT_TRUE(turned.valid);
  EXPECT_TRUE(turned.turned);
  EXPECT_LT(std::abs(std::remainder(turned.theta - M_PI / 2, M_PI)), 2 * kDeg);
  EXPECT_GT(turned.score, kept.score);
}

TEST(ShapeFit, TakesTheHalfTurnWhenTheOutlineTellsAndOnlyThen) {
  const OneHole tee([](double g) { return Tee(g); });
  const ShapeFit f = FitShape(tee.Object(), tee.p(), tee.theta() + M_PI + 5 * kDeg, tee.q(), tee.Kit(), tee.ws);
  ASSERT_TRUE(f.valid);
  EXPECT_TRUE(f.turned);
  EXPECT_LT(std::abs(geometry::WrapAngle(f.theta - tee.theta())), 1.5 * kDeg);
  EXPECT_LT((f.q - tee.q()).norm(), 0.0015);  // within the hole's clearance

  ShapeFitOptions no_flip;
  no_flip.turns = 1;
  EXPECT_FALSE(FitShape(tee.Object(), tee.p(), tee.theta() + M_PI, tee.q(), tee.Kit(), tee.ws, no_flip).turned);

  // A rectangle fits both ways round: the plan's way stays.
  const OneHole rect(Rect);
  const ShapeFit g = FitShape(rect.Object(), rect.p(), rect.theta() + M_PI + 5 * kDeg, rect.q(), rect.Kit(), rect.ws);
  ASSERT_TRUE(g.valid);
  EXPECT_FALSE(g.turned);
  EXPECT_LT(std::abs(geometry::WrapAngle(g.theta - rect.theta() - M_PI)), 2 * kDeg);
}

TEST(ShapeFit, TurnsANearlySymmetricOutlineBackIntoItsTightHole) {
  // A hexagon planned 11 degrees off: its corners rest on the rim, yet the walls tell the turn by
  // little (only the six corners' strips score), so the move's cost decides whether it turns.
  const OneHole hex([](double g) { return Hexagon(g); });
  const double planned = hex.theta() + 11 * kDeg;
  const ShapeFit f = FitShape(hex.Object(), hex.p(), planned, hex.q(), hex.Kit(), hex.ws);
  ASSERT_TRUE(f.valid);
  EXPECT_TRUE(f.tight);
  EXPECT_LT(std::abs(std::remainder(f.theta - hex.theta(), M_PI / 3)), 2 * kDeg);
  // A turn priced as in a wide hole keeps most of the error.
  ShapeFitOptions loose;
  loose.tight_turn_cost = loose.move_cost;
  const ShapeFit kept = FitShape(hex.Object(), hex.p(), planned, hex.q(), hex.Kit(), hex.ws, loose);
  ASSERT_TRUE(kept.valid);
  EXPECT_GT(std::abs(std::remainder(kept.theta - hex.theta(), M_PI / 3)), 5 * kDeg);
  // The same hexagon in a wide hole is not tight, and pays the full price.
  Cell wide;
  wide.Fill(Place(Rectangle(0.16, 0.12), -0.23, 0, 0), 0.020);
  wide.Fill(Place(Rectangle(0.1, 0.09), -0.23, 0, 0), 0.010);
  const ShapeFit w = FitShape(hex.Object(), hex.p(), planned, {-0.23, 0}, wide.Kit(), wide.ws);
  ASSERT_TRUE(w.valid);
  EXPECT_FALSE(w.tight);
}

TEST(ShapeFit, AimsAtTheLowerHoleOfALayeredKit) {
  // A wide upper cavity (floor 15 mm in a 30 mm plate) with the object's own hole (floor 5 mm)
  // off its centre: the fit must seat the object in the lower hole, not centre it in the cavity.
  Cell cell;
  cell.Fill(Place(Rectangle(0.2, 0.16), -0.23, 0, 0), 0.030);
  cell.Fill(Place(Rectangle(0.12, 0.08), -0.23, 0, 0), 0.015);
  const Eigen::Vector2d hole(-0.23 + 0.025, 0.015);
  cell.Fill(Place(Rectangle(0.06, 0.03, 0.0015), hole.x(), hole.y(), 0), 0.005);
  const Outline object = Place(Rectangle(0.06, 0.03), 0.2, 0.0, 0);
  const ShapeFit f = FitShape(cell.Footprint(object), {0.2, 0.0}, 4 * kDeg, hole + Eigen::Vector2d(-0.003, 0.002), cell.Kit(), cell.ws);
  ASSERT_TRUE(f.valid);
  EXPECT_NEAR(f.floor, 0.005, 1e-6);
  EXPECT_LT((f.q - hole).norm(), 0.001);
  EXPECT_LT(std::abs(f.theta), 1.5 * kDeg);
}

TEST(ShapeFit, TheTableIsNoHole) {
  const OneHole cell(Rect);
  // Aimed at the bare table beside the kit: nothing enclosed, no change.
  EXPECT_FALSE(FitShape(cell.Object(), cell.p(), 0, Eigen::Vector2d(-0.40, 0.25), cell.Kit(), cell.ws).valid);
  // Off the kit half altogether.
  EXPECT_FALSE(FitShape(cell.Object(), cell.p(), 0, Eigen::Vector2d(0.1, 0.0), cell.Kit(), cell.ws).valid);
}

}  // namespace
}  // namespace form2fit::planning
