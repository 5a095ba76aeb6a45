#include "form2fit/geometry/convex_decomposition.h"

#include <cmath>
#include <string>

#include <gtest/gtest.h>

#include "form2fit/common/error.h"
#include "form2fit/geometry/test/test_shapes.h"

namespace form2fit::geometry {
namespace {

using namespace testing;  // NOLINT(build/namespaces): the shared test shapes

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

}  // namespace
}  // namespace form2fit::geometry
