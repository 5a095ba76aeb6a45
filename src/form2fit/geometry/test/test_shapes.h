#pragma once
// Shapes and checks shared by the geometry tests.

#include <cmath>
#include <random>
#include <vector>

#include <gtest/gtest.h>

#include "form2fit/geometry/convex_decomposition.h"
#include "form2fit/geometry/polygon.h"

namespace form2fit::geometry::testing {

// Clipper rounds to 1e-7 m; over a ~0.1 m shape with a few hundred vertices that moves areas by
// well under 1e-9 m^2 (a 0.1 m x 0.1 m shape has 1e-2 m^2).
inline constexpr double kAreaTol = 1e-9;
// Exact double arithmetic on coordinates of order 1 leaves errors near 1e-15; allow headroom.
inline constexpr double kExactTol = 1e-12;
// Convexity: |sin| of a reflex turn we accept as straight, matching the decomposition's own test.
inline constexpr double kConvexSinTol = 1e-9;
// Round joins are chords inscribed within 0.1 mm (the arc tolerance) of the true arc, so at most a
// 0.1 mm band along the arc's length is lost.
inline constexpr double kArcTolerance = 1e-4;

inline Polygon LShape() {
  // 0.1 x 0.1 square minus its upper-right 0.06 x 0.06 quarter: area 0.01 - 0.0036 = 0.0064.
  return Polygon{{{0, 0}, {0.1, 0}, {0.1, 0.04}, {0.04, 0.04}, {0.04, 0.1}, {0, 0.1}}, {}};
}

inline Polygon Star(int points, double r_outer, double r_inner) {
  Polygon star;
  for (int k = 0; k < 2 * points; ++k) {
    const double a = M_PI / 2 + k * M_PI / points;
    const double r = k % 2 ? r_inner : r_outer;
    star.outer.emplace_back(r * std::cos(a), r * std::sin(a));
  }
  return star;
}

inline Polygon RegularPolygon(int n, double radius, double phase = 0) {
  Polygon p;
  for (int k = 0; k < n; ++k) {
    const double a = phase + 2 * M_PI * k / n;
    p.outer.emplace_back(radius * std::cos(a), radius * std::sin(a));
  }
  return p;
}

inline Polygon SquareWithRectHole() {
  Polygon p = MakeRectangle(0.1, 0.1);
  Polygon hole = Transformed(MakeRectangle(0.04, 0.02), Pose2{0.01, -0.015, 0});
  std::reverse(hole.outer.begin(), hole.outer.end());
  p.holes.push_back(hole.outer);
  return p;
}

// Every edge of a polygon split into `parts` collinear pieces.
inline Ring Subdivided(const Ring& ring, int parts) {
  Ring out;
  for (size_t k = 0; k < ring.size(); ++k) {
    const Point2& a = ring[k];
    const Point2& b = ring[(k + 1) % ring.size()];
    for (int j = 0; j < parts; ++j) out.push_back(a + (b - a) * (static_cast<double>(j) / parts));
  }
  return out;
}

// A star-shaped outline with seeded radial noise: 200 vertices, radius 5 cm +- 10 %.
inline Polygon NoisyCircle(int n = 200, unsigned seed = 7) {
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
inline Polygon AnimalBlob() {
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
inline void ExpectValidDecomposition(const Polygon& polygon, const std::vector<Ring>& pieces) {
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

}  // namespace form2fit::geometry::testing
