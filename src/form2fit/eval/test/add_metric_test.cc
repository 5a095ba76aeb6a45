#include "form2fit/eval/add_metric.h"

#include <cmath>
#include <limits>

#include <gtest/gtest.h>

namespace form2fit::eval {
namespace {

TEST(AddError, HandComputedCases) {
  const std::vector<Eigen::Vector3d> points = {{0.01, 0, 0}, {-0.01, 0, 0}};
  const geometry::RigidTransform I = geometry::RigidTransform::Identity();
  geometry::RigidTransform shifted = I;
  shifted.translation() = Eigen::Vector3d(0.003, 0.004, 0);
  EXPECT_NEAR(AddError(points, shifted, I), 0.005, 1e-12);
  // A half turn swaps the two points: 2 cm apart each, unless the object has that symmetry.
  geometry::RigidTransform flipped = I;
  flipped.linear() = Eigen::AngleAxisd(M_PI, Eigen::Vector3d::UnitZ()).toRotationMatrix();
  EXPECT_NEAR(AddError(points, flipped, I), 0.02, 1e-12);
  EXPECT_NEAR(AddError(points, flipped, I, 2), 0.0, 1e-12);
  EXPECT_NEAR(AddError(points, flipped, I, 0), 0.0, 1e-12);
  // A quarter turn: each point moves by sqrt(2) cm; order 4 forgives it, order 2 does not.
  geometry::RigidTransform quarter = I;
  quarter.linear() = Eigen::AngleAxisd(M_PI / 2, Eigen::Vector3d::UnitZ()).toRotationMatrix();
  EXPECT_NEAR(AddError(points, quarter, I, 2), 0.01 * std::sqrt(2.0), 1e-12);
  EXPECT_NEAR(AddError(points, quarter, I, 4), 0.0, 1e-12);
  EXPECT_TRUE(std::isinf(AddError({}, I, I)));
}

TEST(AreaUnderCurve, IsTheMeanOfTheMarginsBelowTenCentimetres) {
  const double inf = std::numeric_limits<double>::infinity();
  EXPECT_NEAR(AreaUnderCurve({0, 0.05, inf}), (0.1 + 0.05 + 0) / 3, 1e-12);
  EXPECT_NEAR(AreaUnderCurve({0, 0}), kAddMaxThreshold, 1e-12);  // perfect: 0.1
  EXPECT_NEAR(AreaUnderCurve({0.2}), 0, 1e-12);
  EXPECT_EQ(AreaUnderCurve({}), 0);
  // The same area by integrating the accuracy curve numerically.
  const std::vector<double> errors = {0.001, 0.02, 0.07, 0.3, inf};
  std::vector<double> t;
  for (int i = 0; i <= 10000; ++i) t.push_back(kAddMaxThreshold * i / 10000);
  const std::vector<double> a = AccuracyCurve(errors, t);
  double area = 0;
  for (size_t i = 1; i < t.size(); ++i) area += (a[i] + a[i - 1]) / 2 * (t[i] - t[i - 1]);
  EXPECT_NEAR(area, AreaUnderCurve(errors), 1e-5);
  EXPECT_EQ(AccuracyCurve({0, 0.05, inf}, {0, 0.01, 0.06}), (std::vector<double>{0, 1.0 / 3, 2.0 / 3}));
}

TEST(ModelPoints, TheCollisionPiecesVerticesOnce) {
  kits::ObjectModel o;
  o.pieces = {{{0, 0, 0}, {1, 0, 0}, {0, 1, 0}}, {{1, 0, 0}, {1, 1, 0}}};
  EXPECT_EQ(ModelPoints(o).size(), 4u);
}

}  // namespace
}  // namespace form2fit::eval
