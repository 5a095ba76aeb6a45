#pragma once
/// Small planar helpers and tolerances shared by polygon.cc, convex_decomposition.cc and
/// shape_analysis.cc (not an interface).

#include <algorithm>
#include <cmath>
#include <cstdint>

#include "form2fit/geometry/polygon.h"

namespace form2fit::geometry::detail {

// A point this close to a ring's edge counts as on the boundary (1 nm: far below Clipper's grid).
inline constexpr double kBoundaryEps = 1e-9;
// |sin| of the turn angle below which three vertices count as collinear; removing such a vertex
// changes the area by at most kCollinearSin * |e0| * |e1| / 2.
inline constexpr double kCollinearSin = 1e-12;
// A ring whose |area| is at most this fraction of its bounding-box area counts as zero-area.
inline constexpr double kZeroAreaFraction = 1e-12;

/// Twice the signed area of the triangle a, b, c (positive when counter-clockwise).
inline double Cross(const Point2& a, const Point2& b, const Point2& c) {
  return (b.x() - a.x()) * (c.y() - a.y()) - (b.y() - a.y()) * (c.x() - a.x());
}

/// A directed edge a -> b between vertex indices as one map key.
inline uint64_t EdgeKey(int a, int b) { return (static_cast<uint64_t>(static_cast<uint32_t>(a)) << 32) | static_cast<uint32_t>(b); }

/// Distance from p to the segment a-b.
inline double SegmentDistance(const Point2& p, const Point2& a, const Point2& b) {
  const Point2 ab = b - a;
  const double len2 = ab.squaredNorm();
  double t = len2 > 0 ? (p - a).dot(ab) / len2 : 0.0;
  t = std::clamp(t, 0.0, 1.0);
  return (p - (a + t * ab)).norm();
}

/// Fewer than 3 vertices, or an area at most kZeroAreaFraction of the bounding box's.
inline bool IsZeroArea(const Ring& ring) {
  if (ring.size() < 3) return true;
  double x0 = ring[0].x(), x1 = x0, y0 = ring[0].y(), y1 = y0;
  for (const Point2& p : ring) {
    x0 = std::min(x0, p.x()), x1 = std::max(x1, p.x());
    y0 = std::min(y0, p.y()), y1 = std::max(y1, p.y());
  }
  return !(std::fabs(SignedArea(ring)) > kZeroAreaFraction * (x1 - x0) * (y1 - y0));
}

}  // namespace form2fit::geometry::detail
