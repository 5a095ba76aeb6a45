#include "form2fit/geometry/shape_analysis.h"

#include <cmath>
#include <string>

#include <gtest/gtest.h>

#include "form2fit/common/error.h"
#include "form2fit/geometry/test/test_shapes.h"

namespace form2fit::geometry {
namespace {

using namespace testing;  // NOLINT(build/namespaces): the shared test shapes

TEST(Symmetry, RectangleHasOrder2) { EXPECT_EQ(EstimateRotationalSymmetry({MakeRectangle(0.1, 0.05)}), 2); }

TEST(Symmetry, SquareOrder4) { EXPECT_EQ(EstimateRotationalSymmetry({Transformed(MakeRectangle(0.06, 0.06), Pose2{1, 2, 0.3})}), 4); }

TEST(Symmetry, HexagonOrder6) { EXPECT_EQ(EstimateRotationalSymmetry({RegularPolygon(6, 0.03)}), 6); }

TEST(Symmetry, DiscIsContinuous) { EXPECT_EQ(EstimateRotationalSymmetry({RegularPolygon(128, 0.03)}), 0); }

TEST(Symmetry, LShapeHasNone) { EXPECT_EQ(EstimateRotationalSymmetry({LShape()}), 1); }

TEST(Symmetry, FivePointedStarOrder5) { EXPECT_EQ(EstimateRotationalSymmetry({Star(5, 0.05, 0.02)}), 5); }

TEST(Symmetry, EmptyShapeIsAnInputError) {
  EXPECT_THROW(EstimateRotationalSymmetry({}), InputError);
}

TEST(InteriorPoint, SquareGivesItsCentreWithinTheResolution) {
  const double resolution = 0.001;
  const Point2 p = InteriorPoint(Transformed(MakeRectangle(0.05, 0.05), Pose2{0.3, -0.2, 0.1}), resolution);
  EXPECT_NEAR(p.x(), 0.3, resolution);
  EXPECT_NEAR(p.y(), -0.2, resolution);
}

TEST(InteriorPoint, RectangleGivesAPointOnItsMidLine) {
  // Every point of the mid-line away from the ends is equally good; across, it must be centred.
  const Polygon r = Transformed(MakeRectangle(0.1, 0.02), Pose2{0.3, -0.2, 0});
  const Point2 p = InteriorPoint(r, 0.001);
  EXPECT_NEAR(p.y(), -0.2, 0.001);
  EXPECT_NEAR(DistanceToBoundary(r, p), 0.01, 0.001);
}

TEST(InteriorPoint, AnnulusPointLiesInTheMaterialNotTheHole) {
  Polygon ring = RegularPolygon(64, 0.03);
  Ring hole = RegularPolygon(64, 0.02).outer;
  std::reverse(hole.begin(), hole.end());
  ring.holes.push_back(hole);
  const Point2 p = InteriorPoint(ring);
  EXPECT_TRUE(Contains(ring, p));
  EXPECT_GT(DistanceToBoundary(ring, p), 0.004);  // the wall is 0.01 wide: best clearance ~0.005
}

TEST(InteriorPoint, LShapePointIsDeepInsideACorner) {
  const Polygon l = LShape();
  const Point2 p = InteriorPoint(l, 0.0005);
  EXPECT_TRUE(Contains(l, p));
  // The largest inscribed disc touches both outer edges at the corner and the reflex vertex:
  // centre (c, c) with c = sqrt(2) (0.04 - c), radius c = 0.0234; the refined grid gets within 1 mm.
  EXPECT_GT(DistanceToBoundary(l, p), 0.022);
}

TEST(InteriorPoint, ThinSliverStillGivesAPointInside) {
  const Polygon sliver{{{0, 0}, {0.2, 0}, {0.2, 0.0004}, {0, 0.0004}}, {}};
  EXPECT_TRUE(Contains(sliver, InteriorPoint(sliver, 0.01)));
}

}  // namespace
}  // namespace form2fit::geometry
