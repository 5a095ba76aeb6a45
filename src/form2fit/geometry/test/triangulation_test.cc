#include "form2fit/geometry/triangulation.h"

#include <algorithm>
#include <cmath>
#include <random>
#include <map>
#include <set>

#include <gtest/gtest.h>

#include "form2fit/geometry/test/test_shapes.h"

namespace form2fit::geometry {
namespace {

using namespace testing;  // NOLINT(build/namespaces): the shared test shapes

double TriangleArea(const std::vector<Point2>& v, const Triangle& t) {
  const Point2 &a = v[t[0]], &b = v[t[1]], &c = v[t[2]];
  return 0.5 * ((b.x() - a.x()) * (c.y() - a.y()) - (b.y() - a.y()) * (c.x() - a.x()));
}

// The contract: counter-clockwise triangles of positive area, indices into the rings in order,
// together exactly the polygon (their areas add up to its area, none sticks out, none overlaps
// another: the union's area equals the sum).
void ExpectTriangulates(const Polygon& polygon, const std::vector<Triangle>& triangles) {
  const std::vector<Point2> v = TriangulationVertices(polygon);
  ASSERT_FALSE(triangles.empty());
  double sum = 0;
  PolygonSet as_set;
  for (size_t i = 0; i < triangles.size(); ++i) {
    for (int k : triangles[i]) ASSERT_TRUE(k >= 0 && k < static_cast<int>(v.size())) << "triangle " << i;
    const double area = TriangleArea(v, triangles[i]);
    EXPECT_GT(area, 0) << "triangle " << i << " is not counter-clockwise";
    sum += area;
    as_set.push_back(Polygon{{v[triangles[i][0]], v[triangles[i][1]], v[triangles[i][2]]}, {}});
  }
  EXPECT_NEAR(sum, Area(polygon), kAreaTol);
  // Clipper rounds every triangle's corners to its grid: a share of the tolerance each.
  EXPECT_NEAR(Area(Union(as_set)), sum, kAreaTol * static_cast<double>(triangles.size())) << "triangles overlap";
  EXPECT_NEAR(Area(Difference(as_set, {polygon})), 0, kAreaTol) << "triangles stick out of the polygon";
}

// Across every edge two triangles share, neither's far vertex lies inside the other's circumcircle
// (beyond rounding): the constrained Delaunay property, which keeps long slivers out.
void ExpectLocallyDelaunay(const Polygon& polygon, const std::vector<Triangle>& triangles) {
  const std::vector<Point2> v = TriangulationVertices(polygon);
  std::map<std::pair<int, int>, int> owner;
  for (size_t t = 0; t < triangles.size(); ++t)
    for (int k = 0; k < 3; ++k) owner[{triangles[t][k], triangles[t][(k + 1) % 3]}] = static_cast<int>(t);
  int shared = 0;
  for (const auto& [edge, t1] : owner) {
    const auto other = owner.find({edge.second, edge.first});
    if (other == owner.end()) continue;
    ++shared;
    const Triangle& a = triangles[t1];
    int far = -1;
    for (int k : triangles[other->second])
      if (k != edge.first && k != edge.second) far = k;
    // The in-circle determinant of d against the counter-clockwise triangle a, relative.
    const Point2 u = v[a[0]] - v[far], w = v[a[1]] - v[far], x = v[a[2]] - v[far];
    const double det = u.squaredNorm() * (w.x() * x.y() - w.y() * x.x()) - w.squaredNorm() * (u.x() * x.y() - u.y() * x.x()) +
                       x.squaredNorm() * (u.x() * w.y() - u.y() * w.x());
    const double scale = (u.squaredNorm() + w.squaredNorm() + x.squaredNorm()) * (u.norm() * w.norm() + w.norm() * x.norm() + x.norm() * u.norm());
    EXPECT_LE(det, 1e-9 * scale) << "vertex " << far << " lies inside the circumcircle of triangle " << t1;
  }
  EXPECT_GT(shared, 0);
}

Ring Reversed(Ring r) {
  std::reverse(r.begin(), r.end());
  return r;
}

TEST(Triangulate, SimplePolygonOfNVerticesGivesNMinus2Triangles) {
  for (const Polygon& p : {LShape(), Star(6, 0.03, 0.015), RegularPolygon(9, 0.05), NoisyCircle()}) {
    const std::vector<Triangle> t = Triangulate(p);
    EXPECT_EQ(t.size(), p.outer.size() - 2);
    ExpectTriangulates(p, t);
  }
}

TEST(Triangulate, ClockwiseRingsKeepTheirIndices) {
  const Polygon ccw = SquareWithRectHole();
  const Polygon cw{Reversed(ccw.outer), {Reversed(ccw.holes[0])}};
  ExpectTriangulates(cw, Triangulate(cw));
  // The hole the wrong way round too.
  const Polygon both_ccw{ccw.outer, {Reversed(ccw.holes[0])}};
  ExpectTriangulates(both_ccw, Triangulate(both_ccw));
}

TEST(Triangulate, HoleLeavesItsAreaUncoveredAndUsesItsVertices) {
  const Polygon p = SquareWithRectHole();
  const std::vector<Triangle> t = Triangulate(p);
  // 4 outer + 4 hole vertices, one bridge: 4 + 4 + 2 - 2 triangles.
  EXPECT_EQ(t.size(), 8u);
  std::set<int> used;
  for (const Triangle& tri : t) used.insert(tri.begin(), tri.end());
  for (int k = 4; k < 8; ++k) EXPECT_TRUE(used.count(k)) << "hole vertex " << k << " in no triangle";
  ExpectTriangulates(p, t);
}

TEST(Triangulate, StraightAndRepeatedVerticesAreInNoTriangle) {
  Polygon p{Subdivided(MakeRectangle(0.1, 0.1).outer, 5), {}};
  p.outer.insert(p.outer.begin() + 3, p.outer[3]);  // a repeated point
  const std::vector<Triangle> t = Triangulate(p);
  EXPECT_EQ(t.size(), 2u);
  ExpectTriangulates(p, t);
}

TEST(Triangulate, RayThroughAnOuterVertexAndAlongAnEdge) {
  // The ray from the diamond's rightmost vertex (0.02, 0) meets the outer vertex (0.05, 0).
  Polygon p{Subdivided(MakeRectangle(0.1, 0.1).outer, 2), {}};
  p.holes.push_back({{-0.02, 0}, {0, 0.02}, {0.02, 0}, {0, -0.02}});
  ExpectTriangulates(p, Triangulate(p));
  // The ray from the hole's corner (0, -0.01) runs along the notch's floor (y = -0.01).
  Polygon notch{{{-0.05, -0.05}, {0.05, -0.05}, {0.05, -0.01}, {0.02, -0.01}, {0.02, 0.02}, {0.05, 0.02}, {0.05, 0.05}, {-0.05, 0.05}},
                {{{-0.03, -0.01}, {0.0, -0.01}, {0.0, 0.01}, {-0.03, 0.01}}}};
  ExpectTriangulates(notch, Triangulate(notch));
}

TEST(Triangulate, ReflexVertexInsideTheBridgeTriangleIsTakenInstead) {
  // The ray from the hole's corner (0, -0.01) meets the right edge inside it; the V notch's reflex
  // vertex (0.02, -0.02) lies in the triangle towards that edge's lower endpoint and hides it.
  const Polygon p{{{-0.05, -0.05}, {0.01, -0.05}, {0.02, -0.02}, {0.03, -0.05}, {0.05, -0.05}, {0.05, 0.05}, {-0.05, 0.05}},
                  {{{-0.02, -0.01}, {-0.02, 0.0}, {0.0, 0.0}, {0.0, -0.01}}}};
  ExpectTriangulates(p, Triangulate(p));
}

TEST(Triangulate, ManyHolesBridgedToOneVertex) {
  // Twelve square holes in a row and a column beside it: the column's bridges all meet the outer
  // ring's right edge and end on its lower corner or on the bridges before them.
  Polygon p = MakeRectangle(0.3, 0.3);
  for (int i = 0; i < 6; ++i) {
    p.holes.push_back(Reversed(Transformed(MakeRectangle(0.02, 0.02), Pose2{-0.1 + 0.04 * i, 0, 0}).outer));
    p.holes.push_back(Reversed(Transformed(MakeRectangle(0.02, 0.02), Pose2{0.13, -0.12 + 0.04 * i, 0.3}).outer));
  }
  ExpectTriangulates(p, Triangulate(p));
}

TEST(Triangulate, RandomHolesInNoisyOutlines) {
  std::mt19937 rng(11);
  std::uniform_real_distribution<double> u(-0.025, 0.025), turn(0, M_PI);
  for (int trial = 0; trial < 25; ++trial) {
    Polygon p = NoisyCircle(60 + trial, 100 + trial);
    // Holes well inside the outline (radius >= 45 mm), apart from each other.
    std::vector<Point2> centres;
    for (int attempt = 0; attempt < 40 && centres.size() < 4; ++attempt) {
      const Point2 c(u(rng), u(rng));
      bool apart = true;
      for (const Point2& o : centres) apart = apart && (c - o).norm() > 0.018;
      if (!apart) continue;
      centres.push_back(c);
      const Polygon hole = Transformed(RegularPolygon(3 + attempt % 5, 0.008, turn(rng)), Pose2{c.x(), c.y(), 0});
      p.holes.push_back(hole.outer);
    }
    SCOPED_TRACE(trial);
    ExpectTriangulates(p, Triangulate(p));
  }
}

TEST(Triangulate, AnimalBlobIsCovered) { ExpectTriangulates(AnimalBlob(), Triangulate(AnimalBlob())); }

TEST(Triangulate, NoSliverFromAFarCorner) {
  // A plate with two cavities near one corner (as a kit's lower layer has): ear clipping alone
  // leaves triangles from the far corners to the cavities, 150 mm long and a few wide; the
  // flips leave the Delaunay triangulation, whose triangles are fuller.
  Polygon plate = MakeRectangle(0.17, 0.18);
  plate.holes.push_back(Reversed(Transformed(MakeRectangle(0.11, 0.04), Pose2{-0.018, 0.047, 0.05}).outer));
  plate.holes.push_back(Reversed(Transformed(MakeRectangle(0.10, 0.035), Pose2{0.003, -0.005, 0.14}).outer));
  const std::vector<Triangle> t = Triangulate(plate);
  ExpectTriangulates(plate, t);
  ExpectLocallyDelaunay(plate, t);
  for (int trial = 0; trial < 5; ++trial) {
    Polygon p = NoisyCircle(80, 300 + trial);
    p.holes.push_back(Reversed(RegularPolygon(7, 0.01, 0.1 * trial).outer));
    const std::vector<Triangle> tp = Triangulate(p);
    SCOPED_TRACE(trial);
    ExpectTriangulates(p, tp);
    ExpectLocallyDelaunay(p, tp);
  }
}

TEST(Triangulate, SelfCrossingRingEndsWithTriangles) {
  // A bow tie is not a polygon: what comes out need not cover it, but the cutting ends and every
  // triangle is counter-clockwise.
  const Polygon bow{{{0, 0}, {1, 1}, {1, 0}, {0, 1}}, {}};
  const std::vector<Triangle> t = Triangulate(bow);
  const std::vector<Point2> v = TriangulationVertices(bow);
  for (const Triangle& tri : t) EXPECT_GT(TriangleArea(v, tri), 0);
  // A ring of one repeated point and a hole outside the outer ring.
  EXPECT_TRUE(Triangulate(Polygon{{{0, 0}, {0, 0}, {0, 0}}, {}}).empty());
  Polygon outside = MakeRectangle(0.1, 0.1);
  outside.holes.push_back(Reversed(Transformed(MakeRectangle(0.02, 0.02), Pose2{0.5, 0, 0}).outer));
  const std::vector<Triangle> o = Triangulate(outside);
  EXPECT_FALSE(o.empty());
}

}  // namespace
}  // namespace form2fit::geometry
