#include "form2fit/geometry/polygon.h"

#include <cmath>
#include <random>
#include <string>

#include <gtest/gtest.h>

#include "form2fit/common/error.h"

namespace form2fit::geometry {
namespace {

// Clipper rounds to 1e-7 m; over a ~0.1 m shape with a few hundred vertices that moves areas by
// well under 1e-9 m^2 (a 0.1 m x 0.1 m shape has 1e-2 m^2).
constexpr double kAreaTol = 1e-9;
// Exact double arithmetic on coordinates of order 1 leaves errors near 1e-15; allow headroom.
constexpr double kExactTol = 1e-12;
// Convexity: |sin| of a reflex turn we accept as straight, matching the decomposition's own test.
constexpr double kConvexSinTol = 1e-9;
// Round joins are chords inscribed within 0.1 mm (the arc tolerance) of the true arc, so at most a
// 0.1 mm band along the arc's length is lost.
constexpr double kArcTolerance = 1e-4;

Polygon LShape() {
  // 0.1 x 0.1 square minus its upper-right 0.06 x 0.06 quarter: area 0.01 - 0.0036 = 0.0064.
  return Polygon{{{0, 0}, {0.1, 0}, {0.1, 0.04}, {0.04, 0.04}, {0.04, 0.1}, {0, 0.1}}, {}};
}

Polygon Star(int points, double r_outer, double r_inner) {
  Polygon star;
  for (int k = 0; k < 2 * points; ++k) {
    const double a = M_PI / 2 + k * M_PI / points;
    const double r = k % 2 ? r_inner : r_outer;
    star.outer.emplace_back(r * std::cos(a), r * std::sin(a));
  }
  return star;
}

Polygon RegularPolygon(int n, double radius, double phase = 0) {
  Polygon p;
  for (int k = 0; k < n; ++k) {
    const double a = phase + 2 * M_PI * k / n;
    p.outer.emplace_back(radius * std::cos(a), radius * std::sin(a));
  }
  return p;
}

Polygon SquareWithRectHole() {
  Polygon p = MakeRectangle(0.1, 0.1);
  Polygon hole = Transformed(MakeRectangle(0.04, 0.02), Pose2{0.01, -0.015, 0});
  std::reverse(hole.outer.begin(), hole.outer.end());
  p.holes.push_back(hole.outer);
  return p;
}

// Every edge of a polygon split into `parts` collinear pieces.
Ring Subdivided(const Ring& ring, int parts) {
  Ring out;
  for (size_t k = 0; k < ring.size(); ++k) {
    const Point2& a = ring[k];
    const Point2& b = ring[(k + 1) % ring.size()];
    for (int j = 0; j < parts; ++j) out.push_back(a + (b - a) * (static_cast<double>(j) / parts));
  }
  return out;
}

// A star-shaped outline with seeded radial noise: 200 vertices, radius 5 cm +- 10 %.
Polygon NoisyCircle(int n = 200, unsigned seed = 7) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> noise(-0.1, 0.1);
  Polygon p;
  for (int k = 0; k < n; ++k) {
    const double a = 2 * M_PI * k / n;
    const double r = 0.05 * (1 + noise(rng));
    p.outer.emplace_back(r * std::cos(a), r * std::sin(a));
  }
  return p;
}

// A dog-like blob: body, head, four legs and a tail unioned and rounded by 5 mm; not star-shaped.
Polygon AnimalBlob() {
  PolygonSet parts = {
      Transformed(MakeRectangle(0.08, 0.03), Pose2{0, 0, 0}),            // body
      Transformed(MakeRectangle(0.025, 0.025), Pose2{0.05, 0.02, 0.3}),  // head
      Transformed(MakeRectangle(0.008, 0.03), Pose2{-0.03, -0.025, 0}),  // legs
      Transformed(MakeRectangle(0.008, 0.03), Pose2{-0.015, -0.028, 0.2}),
      Transformed(MakeRectangle(0.008, 0.03), Pose2{0.02, -0.025, -0.1}),
      Transformed(MakeRectangle(0.008, 0.03), Pose2{0.035, -0.027, 0}),
      Transformed(MakeRectangle(0.03, 0.005), Pose2{-0.05, 0.015, 0.6}),  // tail
  };
  const PolygonSet blob = Offset(Union(parts), 0.004);
  EXPECT_EQ(blob.size(), 1u);
  return blob.at(0);
}

// Checks the decomposition contract: convex CCW pieces, pairwise disjoint, covering the polygon.
void ExpectValidDecomposition(const Polygon& polygon, const std::vector<Ring>& pieces) {
  ASSERT_FALSE(pieces.empty());
  double sum = 0;
  for (size_t i = 0; i < pieces.size(); ++i) {
    const Ring& r = pieces[i];
    ASSERT_GE(r.size(), 3u) << "piece " << i;
    EXPECT_GT(SignedArea(r), 0) << "piece " << i << " is not CCW";
    for (size_t k = 0; k < r.size(); ++k) {
      const Point2& a = r[(k + r.size() - 1) % r.size()];
      const Point2& b = r[k];
      const Point2& c = r[(k + 1) % r.size()];
      const Point2 u = b - a, v = c - b;
      const double cross = u.x() * v.y() - u.y() * v.x();
      EXPECT_GE(cross, -kConvexSinTol * u.norm() * v.norm()) << "piece " << i << " reflex at vertex " << k;
    }
    sum += SignedArea(r);
  }
  EXPECT_NEAR(sum, Area(polygon), kAreaTol);
  for (size_t i = 0; i < pieces.size(); ++i) {
    for (size_t j = i + 1; j < pieces.size(); ++j) {
      EXPECT_NEAR(Area(Intersection({Polygon{pieces[i], {}}}, {Polygon{pieces[j], {}}})), 0, kAreaTol)
          << "pieces " << i << " and " << j << " overlap";
    }
  }
  PolygonSet as_set;
  for (const Ring& r : pieces) as_set.push_back(Polygon{r, {}});
  EXPECT_NEAR(Area(Difference(as_set, {polygon})), 0, kAreaTol) << "pieces stick out of the polygon";
}

// ---- Measures ------------------------------------------------------------------------------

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

TEST(ConvexDecomposition, SquareIsOnePiece) {
  const Polygon square = MakeRectangle(0.1, 0.1);
  const std::vector<Ring> pieces = ConvexDecomposition(square);
  EXPECT_EQ(pieces.size(), 1u);
  ExpectValidDecomposition(square, pieces);
}

TEST(ConvexDecomposition, ClockwiseInputGivesCcwPieces) {
  Polygon l = LShape();
  std::reverse(l.outer.begin(), l.outer.end());
  ExpectValidDecomposition(l, ConvexDecomposition(l));
}

TEST(ConvexDecomposition, LShapeGivesConvexPiecesCoveringExactArea) {
  const Polygon l = LShape();
  const std::vector<Ring> pieces = ConvexDecomposition(l);
  EXPECT_EQ(pieces.size(), 2u);  // one diagonal at the reflex corner suffices and HM finds it
  ExpectValidDecomposition(l, pieces);
  double sum = 0;
  for (const Ring& r : pieces) sum += SignedArea(r);
  EXPECT_NEAR(sum, 0.0064, kExactTol);
}

TEST(ConvexDecomposition, StarPiecesAreConvexAndDisjoint) {
  const Polygon star = Star(5, 0.05, 0.02);
  const std::vector<Ring> pieces = ConvexDecomposition(star);
  // Merging can only reduce the n - 2 = 8 triangles of the 10-vertex star.
  EXPECT_LE(pieces.size(), 8u);
  ExpectValidDecomposition(star, pieces);
}

TEST(ConvexDecomposition, RectangularHoleIsLeftUncovered) {
  const Polygon p = SquareWithRectHole();
  const std::vector<Ring> pieces = ConvexDecomposition(p);
  ExpectValidDecomposition(p, pieces);
  PolygonSet as_set;
  for (const Ring& r : pieces) as_set.push_back(Polygon{r, {}});
  EXPECT_FALSE(Contains(as_set, Point2(0.01, -0.015)));
}

TEST(ConvexDecomposition, TwoHolesAndCollinearEdgesAreHandled) {
  Polygon p{Subdivided(MakeRectangle(0.1, 0.06).outer, 4), {}};
  Ring h1 = Subdivided(Transformed(MakeRectangle(0.02, 0.02), Pose2{-0.025, 0, 0}).outer, 3);
  Ring h2 = Transformed(MakeRectangle(0.02, 0.03), Pose2{0.025, 0, 0.4}).outer;
  std::reverse(h1.begin(), h1.end());
  p.holes = {h1, h2};
  ExpectValidDecomposition(p, ConvexDecomposition(p));
}

TEST(ConvexDecomposition, CollinearVerticesGiveCleanPieces) {
  const Polygon square{Subdivided(MakeRectangle(0.1, 0.1).outer, 7), {}};
  const std::vector<Ring> pieces = ConvexDecomposition(square);
  ExpectValidDecomposition(square, pieces);
  ASSERT_EQ(pieces.size(), 1u);
  EXPECT_EQ(pieces[0].size(), 4u);  // the straight vertices are gone
  const Polygon l{Subdivided(LShape().outer, 3), {}};
  ExpectValidDecomposition(l, ConvexDecomposition(l));
}

TEST(ConvexDecomposition, HoleTouchingCollinearWithOuterEdgeIsHandled) {
  // The hole's left edge lies on the line x = -0.03 shared with a notch of the outer ring.
  Polygon p{{{-0.05, -0.05}, {0.05, -0.05}, {0.05, 0.05}, {-0.03, 0.05}, {-0.03, 0.03}, {-0.05, 0.03}}, {}};
  p.holes.push_back({{-0.03, -0.01}, {-0.03, 0.01}, {0.0, 0.01}, {0.0, -0.01}});
  ExpectValidDecomposition(p, ConvexDecomposition(p));
}

TEST(ConvexDecomposition, HoleBridgeThroughAnOuterVertexIsHandled) {
  // The ray from the diamond hole's leftmost vertex (-0.02, 0) hits the outer vertex (-0.05, 0).
  Polygon p{Subdivided(MakeRectangle(0.1, 0.1).outer, 2), {}};
  p.holes.push_back({{-0.02, 0}, {0, 0.02}, {0.02, 0}, {0, -0.02}});
  ExpectValidDecomposition(p, ConvexDecomposition(p));
}

TEST(ConvexDecomposition, NoisyCircleOf200VerticesIsCovered) {
  const Polygon circle = NoisyCircle();
  ExpectValidDecomposition(circle, ConvexDecomposition(circle));
}

TEST(ConvexDecomposition, AnimalBlobIsCovered) {
  const Polygon blob = AnimalBlob();
  EXPECT_GT(blob.outer.size(), 60u);
  ExpectValidDecomposition(blob, ConvexDecomposition(blob));
}

TEST(ConvexDecomposition, SetDecomposesEveryPolygon) {
  const PolygonSet s = {LShape(), Transformed(Star(6, 0.03, 0.015), Pose2{0.3, 0, 0})};
  double sum = 0;
  for (const Ring& r : ConvexDecomposition(s)) sum += SignedArea(r);
  EXPECT_NEAR(sum, Area(s), kAreaTol);
}

TEST(ConvexDecomposition, DegenerateRingsAreRejectedWithTheRingNamed) {
  try {
    ConvexDecomposition(Polygon{{{0, 0}, {1, 0}}, {}});
    FAIL() << "expected InputError";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("outer: ring has 2 distinct vertices"), std::string::npos) << e.what();
  }
  try {
    Polygon p = MakeRectangle(1, 1);
    p.holes.push_back({{0, 0}, {0.1, 0.1}, {0.2, 0.2}});
    ConvexDecomposition(p);
    FAIL() << "expected InputError";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("holes[0]: ring has zero area"), std::string::npos) << e.what();
  }
}

// ---- Symmetry and interior point -----------------------------------------------------------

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

namespace form2fit::geometry {
namespace {

TEST(InteriorPointTieBreak, LongRectanglePicksItsCentre) {
  // Every point on the middle 62 mm of a 100 x 38 mm rectangle is 19 mm from the boundary; the
  // suction point should be the one at the centre, not at an end of that segment.
  const Point2 p = InteriorPoint(MakeRectangle(0.100, 0.038));
  EXPECT_LT(p.norm(), 0.002) << p.transpose();
}

}  // namespace
}  // namespace form2fit::geometry
