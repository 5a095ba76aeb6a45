#include "form2fit/geometry/polygon.h"

#include <cmath>
#include <string>

#include <gtest/gtest.h>

#include "form2fit/common/error.h"
#include "form2fit/geometry/test/test_shapes.h"

namespace form2fit::geometry {
namespace {

using namespace testing;  // NOLINT(build/namespaces): the shared test shapes

TEST(Polygon, BooleansRefuseCoordinatesBeyondTheirRangeWithAnInputError) {
  const Polygon near{{{0, 0}, {1, 0}, {1, 1}, {0, 1}}, {}};
  const Polygon far{{{0, 0}, {1, 0}, {1, 2 * kMaxCoordinate}, {0, 1}}, {}};
  EXPECT_NO_THROW(Union({near}));
  try {
    Union({near, far});
    FAIL() << "no error";
  } catch (const InputError& e) {  // not Clipper's own exception, which the CLI cannot name
    EXPECT_NE(std::string(e.what()).find("is outside the +-1e+05 m polygons may span"), std::string::npos) << e.what();
  }
}

TEST(Polygon, SignedAreaIsPositiveForCcwAndNegativeForCw) {
  Ring ccw = MakeRectangle(2, 3).outer;
  EXPECT_NEAR(SignedArea(ccw), 6, kExactTol);
  std::reverse(ccw.begin(), ccw.end());
  EXPECT_NEAR(SignedArea(ccw), -6, kExactTol);
}

TEST(Polygon, AreaSubtractsHolesWhateverTheirOrientation) {
  Polygon p = MakeRectangle(1, 1);
  p.holes.push_back(MakeRectangle(0.5, 0.5).outer);  // CCW hole: still subtracted
  EXPECT_NEAR(Area(p), 0.75, kExactTol);
}

TEST(Polygon, CentroidAccountsForAnOffCentreHole) {
  Polygon p{{{0, 0}, {1, 0}, {1, 1}, {0, 1}}, {{{0, 0}, {0, 0.5}, {0.5, 0.5}, {0.5, 0}}}};
  // (0.5 * 1 - 0.25 * 0.25) / 0.75 on both axes.
  const double expected = (0.5 - 0.0625) / 0.75;
  EXPECT_NEAR(Centroid(p).x(), expected, kExactTol);
  EXPECT_NEAR(Centroid(p).y(), expected, kExactTol);
}

TEST(Polygon, NormalizedMakesOuterCcwHolesCwAndDropsRepeats) {
  Polygon p{{{0, 0}, {0, 1}, {0, 1}, {1, 1}, {1, 0}, {0, 0}}, {{{0.2, 0.2}, {0.4, 0.2}, {0.4, 0.4}}}};
  const Polygon n = Normalized(p);
  EXPECT_EQ(n.outer.size(), 4u);
  EXPECT_GT(SignedArea(n.outer), 0);
  EXPECT_LT(SignedArea(n.holes[0]), 0);
}

TEST(Polygon, ContainsCountsBoundaryAsInsideAndHolesAsOutside) {
  const Polygon p = SquareWithRectHole();
  EXPECT_TRUE(Contains(p, Point2(-0.04, 0.04)));
  EXPECT_TRUE(Contains(p, Point2(0.05, 0)));     // outer edge
  EXPECT_FALSE(Contains(p, Point2(0.01, -0.015)));  // hole centre
  EXPECT_TRUE(Contains(p, Point2(0.03, -0.015)));   // hole edge
  EXPECT_FALSE(Contains(p, Point2(0.06, 0)));
}

TEST(Polygon, DistanceToBoundaryIncludesHoles) {
  const Polygon p = SquareWithRectHole();
  // Point between the hole's left edge (x = -0.01) and the outer left edge (x = -0.05).
  EXPECT_NEAR(DistanceToBoundary(p, Point2(-0.02, -0.015)), 0.01, kExactTol);
}

TEST(Polygon, BoundingBoxOfSetSpansAllPolygons) {
  const PolygonSet s = {Transformed(MakeRectangle(1, 1), Pose2{-2, 0, 0}), Transformed(MakeRectangle(1, 2), Pose2{3, 0, 0})};
  const Rect2 b = BoundingBox(s);
  EXPECT_NEAR(b.x_min, -2.5, kExactTol);
  EXPECT_NEAR(b.x_max, 3.5, kExactTol);
  EXPECT_NEAR(b.y_min, -1, kExactTol);
  EXPECT_NEAR(b.y_max, 1, kExactTol);
}

// ---- Booleans and offsets ------------------------------------------------------------------

TEST(Offset, NegativeDeltaShrinksSquareBySideMinusTwoDelta) {
  const PolygonSet s = Offset({MakeRectangle(0.1, 0.1)}, -0.01);
  ASSERT_EQ(s.size(), 1u);
  EXPECT_NEAR(Area(s), 0.08 * 0.08, kAreaTol);
}

TEST(Offset, RoundGrowthOfSquareAddsSidesAndQuarterDiscs) {
  const double side = 0.1, d = 0.01;
  const double expected = side * side + 4 * side * d + M_PI * d * d;
  const double area = Area(Offset({MakeRectangle(side, side)}, d));
  EXPECT_LE(area, expected);
  EXPECT_NEAR(area, expected, kArcTolerance * 2 * M_PI * d);
}

TEST(Offset, MiterGrowthOfSquareKeepsSharpCorners) {
  EXPECT_NEAR(Area(Offset({MakeRectangle(0.1, 0.1)}, 0.01, /*miter=*/true)), 0.12 * 0.12, kAreaTol);
}

TEST(Offset, ShrinkingAFrameBeyondItsWidthLeavesNothing) {
  Polygon frame = MakeRectangle(0.1, 0.1);
  frame.holes.push_back(MakeRectangle(0.08, 0.08).outer);
  EXPECT_TRUE(Offset({frame}, -0.011).empty());
}

TEST(Boolean, UnionDifferenceIntersectionOfOverlappingSquares) {
  const PolygonSet a = {MakeRectangle(1, 1)};
  const PolygonSet b = {Transformed(MakeRectangle(1, 1), Pose2{0.5, 0, 0})};
  EXPECT_NEAR(Area(Union(a, b)), 1.5, kAreaTol);
  EXPECT_NEAR(Area(Intersection(a, b)), 0.5, kAreaTol);
  EXPECT_NEAR(Area(Difference(a, b)), 0.5, kAreaTol);
  EXPECT_NEAR(IoU(a, b), 1.0 / 3, kAreaTol);
}

TEST(Boolean, DifferenceCutsAHoleThatComesBackClockwise) {
  const PolygonSet s = Difference({MakeRectangle(1, 1)}, {MakeRectangle(0.5, 0.5)});
  ASSERT_EQ(s.size(), 1u);
  ASSERT_EQ(s[0].holes.size(), 1u);
  EXPECT_GT(SignedArea(s[0].outer), 0);
  EXPECT_LT(SignedArea(s[0].holes[0]), 0);
  EXPECT_NEAR(Area(s), 0.75, kAreaTol);
}

TEST(Boolean, IslandInsideAHoleStaysASeparatePolygon) {
  Polygon frame = MakeRectangle(1, 1);
  frame.holes.push_back(MakeRectangle(0.6, 0.6).outer);
  const PolygonSet s = Union({frame, MakeRectangle(0.2, 0.2)});
  EXPECT_EQ(s.size(), 2u);
  EXPECT_NEAR(Area(s), 1 - 0.36 + 0.04, kAreaTol);
}

TEST(Boolean, IoUOfEmptySetsIsZero) { EXPECT_EQ(IoU({}, {}), 0.0); }

// ---- Ring operations -----------------------------------------------------------------------

TEST(MiterOffset, SquareGrowsToSideAPlusTwoD) {
  const double side = 0.1, d = 0.005;
  const Ring grown = MiterOffsetRing(MakeRectangle(side, side).outer, d);
  ASSERT_EQ(grown.size(), 4u);
  EXPECT_NEAR(SignedArea(grown), (side + 2 * d) * (side + 2 * d), kExactTol);
  for (const Point2& p : grown) {
    EXPECT_NEAR(std::fabs(p.x()), side / 2 + d, kExactTol);
    EXPECT_NEAR(std::fabs(p.y()), side / 2 + d, kExactTol);
  }
}

TEST(MiterOffset, MovesOutwardWhateverTheOrientation) {
  Ring cw = MakeRectangle(0.1, 0.1).outer;
  std::reverse(cw.begin(), cw.end());
  EXPECT_NEAR(std::fabs(SignedArea(MiterOffsetRing(cw, 0.005))), 0.11 * 0.11, kExactTol);
  EXPECT_NEAR(std::fabs(SignedArea(MiterOffsetRing(cw, -0.005))), 0.09 * 0.09, kExactTol);
}

TEST(MiterOffset, CollinearVertexMovesWithItsEdgeAndCountIsKept) {
  const Ring ring = Subdivided(MakeRectangle(0.1, 0.1).outer, 2);  // 8 vertices, 4 of them straight
  const Ring grown = MiterOffsetRing(ring, 0.01);
  ASSERT_EQ(grown.size(), ring.size());
  EXPECT_NEAR(SignedArea(grown), 0.12 * 0.12, kExactTol);
  EXPECT_NEAR(grown[1].y(), -0.06, kExactTol);  // midpoint of the bottom edge moved down by d
}

TEST(MiterOffset, LShapeReflexCornerMovesInward) {
  const Ring grown = MiterOffsetRing(LShape().outer, 0.01);
  // The reflex corner (0.04, 0.04) moves to (0.05, 0.05); the L grows to 0.12 x 0.12 minus 0.06 x 0.06.
  EXPECT_NEAR(grown[3].x(), 0.05, kExactTol);
  EXPECT_NEAR(grown[3].y(), 0.05, kExactTol);
  EXPECT_NEAR(SignedArea(grown), 0.12 * 0.12 - 0.06 * 0.06, kExactTol);
}

TEST(IsSimple, SquareIsSimpleAndBowtieIsNot) {
  EXPECT_TRUE(IsSimple(MakeRectangle(1, 1).outer));
  EXPECT_FALSE(IsSimple({{0, 0}, {1, 1}, {1, 0}, {0, 1}}));
}

TEST(IsSimple, VertexTouchingANonAdjacentEdgeIsNotSimple) {
  EXPECT_FALSE(IsSimple({{0, 0}, {2, 0}, {2, 1}, {1, 0}, {0, 1}}));  // vertex (1, 0) on the bottom edge
}

TEST(IsSimple, GrowingAUNotchPastHalfItsWidthIsNotSimple) {
  // A 0.02 wide notch: growing the walls by more than 0.01 makes the two top edges overlap.
  const Ring u = {{0, 0}, {0.1, 0}, {0.1, 0.1}, {0.06, 0.1}, {0.06, 0.03}, {0.04, 0.03}, {0.04, 0.1}, {0, 0.1}};
  EXPECT_TRUE(IsSimple(MiterOffsetRing(u, 0.005)));
  EXPECT_FALSE(IsSimple(MiterOffsetRing(u, 0.015)));
}

TEST(Simplify, DropsCollinearVerticesOfASquare) {
  const Ring s = Simplify(Subdivided(MakeRectangle(1, 1).outer, 5), 1e-9);
  EXPECT_EQ(s.size(), 4u);
  EXPECT_NEAR(SignedArea(s), 1, kExactTol);
}

TEST(Simplify, KeepsAtLeastThreeVertices) {
  EXPECT_EQ(Simplify(NoisyCircle().outer, 10.0).size(), 3u);
}

TEST(Simplify, StaysWithinToleranceOfTheOriginal) {
  const Polygon circle = NoisyCircle();
  const double tol = 0.002;
  const Polygon s = Simplify(circle, tol);
  EXPECT_LT(s.outer.size(), circle.outer.size());
  for (const Point2& p : circle.outer) EXPECT_LE(DistanceToBoundary(s, p), tol + kExactTol);
}

// ---- Convex decomposition ------------------------------------------------------------------

}  // namespace
}  // namespace form2fit::geometry
