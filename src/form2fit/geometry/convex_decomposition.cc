#include "form2fit/geometry/convex_decomposition.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>
#include <limits>
#include <unordered_map>
#include <utility>

#include <fmt/format.h>

#include "form2fit/common/error.h"
#include "form2fit/geometry/polygon_detail.h"
#include "form2fit/geometry/triangulation.h"

namespace form2fit::geometry {
namespace {

using detail::Cross;
using detail::EdgeKey;
using detail::IsZeroArea;
using detail::kCollinearSin;

// True if the turn p -> q -> r is left or straight, within kCollinearSin.
bool ConvexTurn(const Point2& p, const Point2& q, const Point2& r) {
  return Cross(p, q, r) >= -kCollinearSin * (q - p).norm() * (r - q).norm();
}

// Hertel & Mehlhorn, "Fast triangulation of the plane with respect to simple polygons" (1983):
// remove diagonals of a triangulation whenever both pieces they separate merge into a convex one.
std::vector<Ring> HertelMehlhorn(const std::vector<Point2>& points, const std::vector<Triangle>& triangles) {
  const int num_tris = static_cast<int>(triangles.size());
  std::vector<std::vector<int>> pieces(num_tris);
  std::vector<int> parent(num_tris);
  for (int t = 0; t < num_tris; ++t) {
    pieces[t] = {triangles[t][0], triangles[t][1], triangles[t][2]};
    parent[t] = t;
  }
  auto find = [&parent](int t) {
    while (parent[t] != t) t = parent[t] = parent[parent[t]];
    return t;
  };

  // Directed triangle edges; an edge whose reverse also belongs to a triangle is a diagonal.
  std::unordered_map<uint64_t, int> edge_owner;
  edge_owner.reserve(3 * num_tris);
  for (int t = 0; t < num_tris; ++t) {
    for (int k = 0; k < 3; ++k) edge_owner.emplace(EdgeKey(triangles[t][k], triangles[t][(k + 1) % 3]), t);
  }
  struct Diagonal {
    int a, b, left, right;  // left owns a -> b, right owns b -> a
  };
  std::vector<Diagonal> diagonals;
  for (int t = 0; t < num_tris; ++t) {
    for (int k = 0; k < 3; ++k) {
      const int a = triangles[t][k], b = triangles[t][(k + 1) % 3];
      if (a >= b) continue;
      auto it = edge_owner.find(EdgeKey(b, a));
      if (it != edge_owner.end() && it->second != t) diagonals.push_back({a, b, t, it->second});
    }
  }

  // Rotates ring so that it starts at the vertex following the edge from -> to; returns false if
  // the ring has no such edge.
  auto rotate_after = [](std::vector<int>& ring, int from, int to) {
    const size_t n = ring.size();
    for (size_t k = 0; k < n; ++k) {
      if (ring[k] == from && ring[(k + 1) % n] == to) {
        std::rotate(ring.begin(), ring.begin() + (k + 1) % n, ring.end());
        return true;
      }
    }
    return false;
  };

  for (const Diagonal& d : diagonals) {
    const int p = find(d.left), q = find(d.right);
    if (p == q) continue;  // already merged around a hole bridge: merging again would enclose it
    std::vector<int>& P = pieces[p];
    std::vector<int>& Q = pieces[q];
    // P = [b, ..., a] and Q = [a, ..., b] after rotation. A degenerate outline (repeated or
    // collinear vertices, as a corrupt mesh's footprint has: fuzz/regressions/mesh) can leave a
    // diagonal that is not an edge of both pieces: they stay apart, convex as they are.
    if (!rotate_after(P, d.a, d.b) || !rotate_after(Q, d.b, d.a)) continue;
    const size_t np = P.size(), nq = Q.size();
    const Point2& a = points[d.a];
    const Point2& b = points[d.b];
    if (!ConvexTurn(points[P[np - 2]], a, points[Q[1]]) || !ConvexTurn(points[Q[nq - 2]], b, points[P[1]])) {
      continue;
    }
    P.insert(P.end(), Q.begin() + 1, Q.end() - 1);
    Q.clear();
    parent[q] = p;
  }

  std::vector<Ring> out;
  for (int t = 0; t < num_tris; ++t) {
    if (find(t) != t) continue;
    Ring ring;
    for (int v : pieces[t]) ring.push_back(points[v]);
    // Drop vertices where merging left a straight angle.
    Ring clean;
    const size_t n = ring.size();
    for (size_t k = 0; k < n; ++k) {
      const Point2& prev = ring[(k + n - 1) % n];
      const Point2& next = ring[(k + 1) % n];
      const double cross = Cross(prev, ring[k], next);
      if (std::fabs(cross) > kCollinearSin * (ring[k] - prev).norm() * (next - ring[k]).norm()) {
        clean.push_back(ring[k]);
      }
    }
    if (clean.size() >= 3) out.push_back(std::move(clean));
  }
  return out;
}

}  // namespace

// ---- Convex decomposition ------------------------------------------------------------------

std::vector<Ring> ConvexDecomposition(const Polygon& polygon) {
  const Polygon p = Normalized(polygon);
  ProblemList problems("ConvexDecomposition");
  auto check = [&problems](const Ring& ring, const std::string& name) {
    if (ring.size() < 3) {
      problems.Add(name, fmt::format("ring has {} distinct vertices, need >= 3", ring.size()));
    } else if (IsZeroArea(ring)) {
      problems.Add(name, fmt::format("ring has zero area ({} m^2)", std::fabs(SignedArea(ring))));
    }
  };
  check(p.outer, "outer");
  for (size_t h = 0; h < p.holes.size(); ++h) check(p.holes[h], fmt::format("holes[{}]", h));
  problems.ThrowIfAny();

  return HertelMehlhorn(TriangulationVertices(p), Triangulate(p));
}

std::vector<Ring> ConvexDecomposition(const PolygonSet& polygons) {
  std::vector<Ring> out;
  for (const Polygon& polygon : polygons) {
    std::vector<Ring> pieces = ConvexDecomposition(polygon);
    out.insert(out.end(), std::make_move_iterator(pieces.begin()), std::make_move_iterator(pieces.end()));
  }
  return out;
}

Ring ConvexHull(std::vector<Point2> points) {
  std::sort(points.begin(), points.end(), [](const Point2& a, const Point2& b) { return a.x() < b.x() || (a.x() == b.x() && a.y() < b.y()); });
  points.erase(std::unique(points.begin(), points.end()), points.end());
  if (points.size() < 3) return points;
  auto cross = [](const Point2& o, const Point2& a, const Point2& b) {
    return (a.x() - o.x()) * (b.y() - o.y()) - (a.y() - o.y()) * (b.x() - o.x());
  };
  Ring hull(2 * points.size());
  size_t k = 0;
  for (size_t i = 0; i < points.size(); ++i) {
    while (k >= 2 && cross(hull[k - 2], hull[k - 1], points[i]) <= 0) --k;
    hull[k++] = points[i];
  }
  for (size_t i = points.size() - 1, t = k + 1; i-- > 0;) {
    while (k >= t && cross(hull[k - 2], hull[k - 1], points[i]) <= 0) --k;
    hull[k++] = points[i];
  }
  hull.resize(k - 1);
  return hull;
}

std::vector<Ring> ApproximateConvexDecomposition(const PolygonSet& polygons, double tolerance) {
  std::vector<Ring> pieces = ConvexDecomposition(polygons);
  std::vector<double> areas;
  for (const Ring& r : pieces) areas.push_back(std::fabs(SignedArea(r)));
  // Two pieces are neighbours when they share at least two vertices (a diagonal of the partition).
  auto shares_edge = [](const Ring& a, const Ring& b) {
    constexpr double kSame = 1e-12;  // m^2: vertices of one partition coincide exactly
    int shared = 0;
    for (const auto& p : a)
      for (const auto& q : b)
        if ((p - q).squaredNorm() < kSame && ++shared >= 2) return true;
    return false;
  };
  // A merged hull must also stay within `tolerance` of the outline: the area bound alone let one
  // hull bridge a concavity 2.3 mm deep (the turtle's flippers), deeper than a cavity's clearance.
  const PolygonSet allowed = Offset(polygons, tolerance);
  constexpr double kOutsideEps = 1e-8;  // m^2 (0.01 mm^2): Clipper's rounding of the offset arcs
  while (pieces.size() > 1) {
    double best_excess = std::numeric_limits<double>::infinity();
    size_t bi = 0, bj = 0;
    Ring best_hull;
    for (size_t i = 0; i < pieces.size(); ++i)
      for (size_t j = i + 1; j < pieces.size(); ++j) {
        if (!shares_edge(pieces[i], pieces[j])) continue;
        std::vector<Point2> pts = pieces[i];
        pts.insert(pts.end(), pieces[j].begin(), pieces[j].end());
        Ring hull = ConvexHull(pts);
        const double area = std::fabs(SignedArea(hull));
        const double excess = area - areas[i] - areas[j];
        if (excess > tolerance * std::sqrt(area) || excess >= best_excess) continue;
        if (Area(Difference({Polygon{hull, {}}}, allowed)) > kOutsideEps) continue;
        best_excess = excess;
        bi = i;
        bj = j;
        best_hull = std::move(hull);
      }
    if (best_hull.empty()) break;
    pieces[bi] = std::move(best_hull);
    areas[bi] = std::fabs(SignedArea(pieces[bi]));
    pieces.erase(pieces.begin() + long(bj));
    areas.erase(areas.begin() + long(bj));
  }
  return pieces;
}

}  // namespace form2fit::geometry
