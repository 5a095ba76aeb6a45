#include "form2fit/geometry/polygon.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>
#include <limits>
#include <unordered_map>
#include <utility>

#include <fmt/format.h>
#include <polyclipping/clipper.hpp>

#include "form2fit/common/error.h"
#include "form2fit/geometry/polygon_detail.h"

namespace form2fit::geometry {
namespace {

namespace cl = ClipperLib;
using detail::Cross;
using detail::kBoundaryEps;
using detail::SegmentDistance;

// Round joins of Offset approximate arcs to within this distance, metres.
constexpr double kArcTolerance = 1e-4;
// Miter joins of Offset are squared off beyond this multiple of delta.
constexpr double kMiterLimit = 3.0;
// Crossing-number test; points on the boundary are reported by `on_boundary`.
bool InsideRing(const Ring& ring, const Point2& p, bool* on_boundary) {
  const size_t n = ring.size();
  bool inside = false;
  *on_boundary = false;
  for (size_t i = 0, j = n - 1; i < n; j = i++) {
    const Point2& a = ring[i];
    const Point2& b = ring[j];
    if (SegmentDistance(p, a, b) <= kBoundaryEps) {
      *on_boundary = true;
      return true;
    }
    if ((a.y() > p.y()) != (b.y() > p.y())) {
      const double x = a.x() + (p.y() - a.y()) * (b.x() - a.x()) / (b.y() - a.y());
      if (p.x() < x) inside = !inside;
    }
  }
  return inside;
}

Ring Dedup(const Ring& ring) {
  Ring out;
  out.reserve(ring.size());
  for (const Point2& p : ring) {
    if (out.empty() || p != out.back()) out.push_back(p);
  }
  while (out.size() > 1 && out.front() == out.back()) out.pop_back();
  return out;
}

// ---- Clipper conversions -------------------------------------------------------------------

cl::Path ToPath(const Ring& ring) {
  cl::Path path;
  path.reserve(ring.size());
  for (const Point2& p : ring) {
    // Clipper throws (and std::llround overflows) outside its range; callers check their inputs'
    // units (kits: kMaxKitExtent), this is the last line.
    if (!(std::fabs(p.x()) <= kMaxCoordinate && std::fabs(p.y()) <= kMaxCoordinate))
      throw GeometryError(fmt::format("polygon point ({}, {}) m is outside the +-{:.0g} m polygons may span", p.x(), p.y(), kMaxCoordinate));
    path.emplace_back(static_cast<cl::cInt>(std::llround(p.x() * kClipperScale)),
                      static_cast<cl::cInt>(std::llround(p.y() * kClipperScale)));
  }
  return path;
}

Ring ToRing(const cl::Path& path) {
  Ring ring;
  ring.reserve(path.size());
  for (const cl::IntPoint& q : path) {
    ring.emplace_back(static_cast<double>(q.X) / kClipperScale, static_cast<double>(q.Y) / kClipperScale);
  }
  return ring;
}

// Outer rings CCW and holes CW, so that the non-zero fill rule sees holes as holes.
cl::Paths ToPaths(const PolygonSet& polygons) {
  cl::Paths paths;
  for (const Polygon& polygon : polygons) {
    const Polygon p = Normalized(polygon);
    if (p.outer.size() >= 3) paths.push_back(ToPath(p.outer));
    for (const Ring& hole : p.holes) {
      if (hole.size() >= 3) paths.push_back(ToPath(hole));
    }
  }
  return paths;
}

void CollectOuter(const cl::PolyNode& node, PolygonSet* out) {
  Polygon polygon;
  polygon.outer = ToRing(node.Contour);
  for (const cl::PolyNode* hole : node.Childs) {
    polygon.holes.push_back(ToRing(hole->Contour));
    for (const cl::PolyNode* island : hole->Childs) CollectOuter(*island, out);
  }
  out->push_back(Normalized(std::move(polygon)));
}

PolygonSet FromTree(const cl::PolyTree& tree) {
  PolygonSet out;
  for (const cl::PolyNode* node : tree.Childs) CollectOuter(*node, &out);
  return out;
}

PolygonSet Boolean(cl::ClipType type, const PolygonSet& a, const PolygonSet& b) {
  // No StrictlySimple(): in Clipper 6.4.2 it stops the union from joining polygons that share
  // edges (a triangulated annulus comes back as a dozen touching pieces).
  const cl::Paths pa = ToPaths(a), pb = ToPaths(b);
  if (pa.empty() && pb.empty()) return {};  // Clipper reports failure on empty input
  cl::Clipper clipper;
  clipper.AddPaths(pa, cl::ptSubject, true);
  clipper.AddPaths(pb, cl::ptClip, true);
  cl::PolyTree tree;
  // Clipper 6.4.2's Execute fails on some degenerate input (near-coincident edges of a corrupt
  // mesh, found by fuzz/regressions/mesh): the input's fault, not ours.
  if (!clipper.Execute(type, tree, cl::pftNonZero, cl::pftNonZero))
    throw GeometryError("a polygon operation failed on degenerate outlines (Clipper could not resolve their edges)");
  return FromTree(tree);
}

}  // namespace


// ---- Measures ------------------------------------------------------------------------------

double SignedArea(const Ring& ring) {
  const size_t n = ring.size();
  if (n < 3) return 0.0;
  double sum = 0;
  for (size_t i = 0, j = n - 1; i < n; j = i++) {
    // Relative to ring[0] to keep precision far from the origin.
    const Point2 a = ring[j] - ring[0], b = ring[i] - ring[0];
    sum += a.x() * b.y() - b.x() * a.y();
  }
  return sum / 2;
}

double Area(const Polygon& polygon) {
  double area = std::fabs(SignedArea(polygon.outer));
  for (const Ring& hole : polygon.holes) area -= std::fabs(SignedArea(hole));
  return area;
}

double Area(const PolygonSet& polygons) {
  double area = 0;
  for (const Polygon& p : polygons) area += Area(p);
  return area;
}

namespace {

// Signed area and first moment of a ring (sign as oriented).
void RingMoments(const Ring& ring, double* area, Point2* moment) {
  *area = 0;
  moment->setZero();
  const size_t n = ring.size();
  if (n < 3) return;
  const Point2 o = ring[0];
  for (size_t i = 0, j = n - 1; i < n; j = i++) {
    const Point2 a = ring[j] - o, b = ring[i] - o;
    const double c = a.x() * b.y() - b.x() * a.y();
    *area += c / 2;
    *moment += c * (a + b) / 6;
  }
  *moment += *area * o;
}

}  // namespace

Point2 Centroid(const Polygon& polygon) {
  double total = 0;
  Point2 moment = Point2::Zero();
  double a;
  Point2 m;
  RingMoments(polygon.outer, &a, &m);
  const double sign = a >= 0 ? 1.0 : -1.0;
  total += sign * a;
  moment += sign * m;
  for (const Ring& hole : polygon.holes) {
    RingMoments(hole, &a, &m);
    const double s = a >= 0 ? -1.0 : 1.0;
    total += s * a;
    moment += s * m;
  }
  if (total > 0) return moment / total;
  // No area: the vertex mean, so that degenerate shapes still get a sensible reference point.
  if (polygon.outer.empty()) return Point2::Zero();
  Point2 mean = Point2::Zero();
  for (const Point2& p : polygon.outer) mean += p;
  return mean / static_cast<double>(polygon.outer.size());
}

Point2 Centroid(const PolygonSet& polygons) {
  double total = 0;
  Point2 moment = Point2::Zero();
  for (const Polygon& p : polygons) {
    const double a = Area(p);
    total += a;
    moment += a * Centroid(p);
  }
  if (total > 0) return moment / total;
  if (polygons.empty()) return Point2::Zero();
  return Centroid(polygons.front());
}

Polygon Normalized(Polygon polygon) {
  polygon.outer = Dedup(polygon.outer);
  if (SignedArea(polygon.outer) < 0) std::reverse(polygon.outer.begin(), polygon.outer.end());
  for (Ring& hole : polygon.holes) {
    hole = Dedup(hole);
    if (SignedArea(hole) > 0) std::reverse(hole.begin(), hole.end());
  }
  return polygon;
}

bool Contains(const Polygon& polygon, const Point2& p) {
  if (polygon.outer.size() < 3) return false;
  bool boundary;
  if (!InsideRing(polygon.outer, p, &boundary)) return false;
  if (boundary) return true;
  for (const Ring& hole : polygon.holes) {
    if (hole.size() < 3) continue;
    if (InsideRing(hole, p, &boundary) && !boundary) return false;
  }
  return true;
}

bool Contains(const PolygonSet& polygons, const Point2& p) {
  return std::any_of(polygons.begin(), polygons.end(), [&p](const Polygon& q) { return Contains(q, p); });
}

double DistanceToBoundary(const Polygon& polygon, const Point2& p) {
  double best = std::numeric_limits<double>::infinity();
  auto scan = [&](const Ring& ring) {
    const size_t n = ring.size();
    for (size_t i = 0, j = n - 1; i < n; j = i++) best = std::min(best, SegmentDistance(p, ring[j], ring[i]));
  };
  scan(polygon.outer);
  for (const Ring& hole : polygon.holes) scan(hole);
  return best;
}

Rect2 BoundingBox(const Polygon& polygon) {
  if (polygon.outer.empty()) return Rect2{};
  Rect2 box{polygon.outer[0].x(), polygon.outer[0].y(), polygon.outer[0].x(), polygon.outer[0].y()};
  for (const Point2& p : polygon.outer) {
    box.x_min = std::min(box.x_min, p.x()), box.x_max = std::max(box.x_max, p.x());
    box.y_min = std::min(box.y_min, p.y()), box.y_max = std::max(box.y_max, p.y());
  }
  return box;
}

Rect2 BoundingBox(const PolygonSet& polygons) {
  bool first = true;
  Rect2 box;
  for (const Polygon& polygon : polygons) {
    if (polygon.outer.empty()) continue;
    const Rect2 b = BoundingBox(polygon);
    if (first) {
      box = b;
      first = false;
    } else {
      box.x_min = std::min(box.x_min, b.x_min), box.x_max = std::max(box.x_max, b.x_max);
      box.y_min = std::min(box.y_min, b.y_min), box.y_max = std::max(box.y_max, b.y_max);
    }
  }
  return box;
}

Polygon Transformed(const Polygon& polygon, const Pose2& X) {
  Polygon out = polygon;
  for (Point2& p : out.outer) p = X * p;
  for (Ring& hole : out.holes) {
    for (Point2& p : hole) p = X * p;
  }
  return out;
}

PolygonSet Transformed(const PolygonSet& polygons, const Pose2& X) {
  PolygonSet out;
  out.reserve(polygons.size());
  for (const Polygon& p : polygons) out.push_back(Transformed(p, X));
  return out;
}

Polygon MakeRectangle(double width, double height) {
  const double w = width / 2, h = height / 2;
  return Polygon{{Point2(-w, -h), Point2(w, -h), Point2(w, h), Point2(-w, h)}, {}};
}

// ---- Booleans and offsets ------------------------------------------------------------------

PolygonSet Offset(const PolygonSet& polygons, double delta, bool miter) {
  cl::ClipperOffset offset(kMiterLimit, kArcTolerance * kClipperScale);
  offset.AddPaths(ToPaths(polygons), miter ? cl::jtMiter : cl::jtRound, cl::etClosedPolygon);
  cl::PolyTree tree;
  offset.Execute(tree, delta * kClipperScale);
  return FromTree(tree);
}

PolygonSet Union(const PolygonSet& a, const PolygonSet& b) { return Boolean(cl::ctUnion, a, b); }

PolygonSet Difference(const PolygonSet& a, const PolygonSet& b) { return Boolean(cl::ctDifference, a, b); }

PolygonSet Intersection(const PolygonSet& a, const PolygonSet& b) { return Boolean(cl::ctIntersection, a, b); }

double IoU(const PolygonSet& a, const PolygonSet& b) {
  const double uni = Area(Union(a, b));
  if (!(uni > 0)) return 0.0;
  return Area(Intersection(a, b)) / uni;
}

// ---- Ring operations -----------------------------------------------------------------------

Ring MiterOffsetRing(const Ring& ring, double delta) {
  const size_t n = ring.size();
  if (n < 3) return ring;
  // Outward normal of edge k (ring[k] -> ring[k+1]) is its right-hand normal for a CCW ring.
  const double orientation = SignedArea(ring) >= 0 ? 1.0 : -1.0;
  std::vector<Point2> normals(n);
  std::vector<bool> valid(n, false);
  for (size_t k = 0; k < n; ++k) {
    const Point2 e = ring[(k + 1) % n] - ring[k];
    const double len = e.norm();
    if (len > 0) {
      normals[k] = orientation * Point2(e.y(), -e.x()) / len;
      valid[k] = true;
    }
  }
  // A zero-length edge borrows the normal of the nearest valid edge before it (cyclically).
  const auto last_valid = std::find(valid.rbegin(), valid.rend(), true);
  if (last_valid == valid.rend()) return ring;  // every vertex in one place
  Point2 last = normals[valid.rend() - last_valid - 1];
  for (size_t k = 0; k < n; ++k) {
    if (valid[k]) {
      last = normals[k];
    } else {
      normals[k] = last;
    }
  }
  Ring out(n);
  for (size_t k = 0; k < n; ++k) {
    const Point2& n0 = normals[(k + n - 1) % n];
    const Point2& n1 = normals[k];
    const double c = 1.0 + n0.dot(n1);
    // Where the moved edges meet: p + delta (n0 + n1) / (1 + n0.n1). For a spike (edges folding
    // back, c ~ 0) there is no meeting point; move along the first normal instead.
    out[k] = c > 1e-9 ? Point2(ring[k] + delta * (n0 + n1) / c) : Point2(ring[k] + delta * n0);
  }
  return out;
}

bool IsSimple(const Ring& ring) {
  const size_t n = ring.size();
  if (n < 3) return false;
  auto orient = [](const Point2& a, const Point2& b, const Point2& c) {
    const double v = Cross(a, b, c);
    return v > 0 ? 1 : (v < 0 ? -1 : 0);
  };
  auto on_segment = [](const Point2& p, const Point2& q, const Point2& r) {
    return q.x() <= std::max(p.x(), r.x()) && q.x() >= std::min(p.x(), r.x()) && q.y() <= std::max(p.y(), r.y()) &&
           q.y() >= std::min(p.y(), r.y());
  };
  auto intersects = [&](const Point2& p1, const Point2& q1, const Point2& p2, const Point2& q2) {
    const int o1 = orient(p1, q1, p2), o2 = orient(p1, q1, q2), o3 = orient(p2, q2, p1), o4 = orient(p2, q2, q1);
    if (o1 != o2 && o3 != o4) return true;
    return (o1 == 0 && on_segment(p1, p2, q1)) || (o2 == 0 && on_segment(p1, q2, q1)) ||
           (o3 == 0 && on_segment(p2, p1, q2)) || (o4 == 0 && on_segment(p2, q1, q2));
  };
  // Edge bounding boxes, sorted by x_min, so that each edge is only tested against edges whose
  // x-extent overlaps it.
  struct Box {
    double x0, x1, y0, y1;
    size_t k;
  };
  std::vector<Box> boxes(n);
  for (size_t k = 0; k < n; ++k) {
    const Point2 &a = ring[k], &b = ring[(k + 1) % n];
    boxes[k] = {std::min(a.x(), b.x()), std::max(a.x(), b.x()), std::min(a.y(), b.y()), std::max(a.y(), b.y()), k};
  }
  std::sort(boxes.begin(), boxes.end(), [](const Box& u, const Box& v) { return u.x0 < v.x0; });
  for (size_t u = 0; u < n; ++u) {
    for (size_t v = u + 1; v < n && boxes[v].x0 <= boxes[u].x1; ++v) {
      if (boxes[v].y0 > boxes[u].y1 || boxes[v].y1 < boxes[u].y0) continue;
      const size_t i = boxes[u].k, j = boxes[v].k;
      if ((i + 1) % n == j || (j + 1) % n == i) continue;  // adjacent edges share a vertex
      if (intersects(ring[i], ring[(i + 1) % n], ring[j], ring[(j + 1) % n])) return false;
    }
  }
  return true;
}

Ring Simplify(const Ring& ring, double tolerance) {
  const size_t n = ring.size();
  if (n <= 3) return ring;
  // Anchors: the vertex farthest from vertex 0, and the vertex farthest from that one.
  auto farthest_from = [&](const Point2& p) {
    size_t best = 0;
    double best_d = -1;
    for (size_t k = 0; k < n; ++k) {
      const double d = (ring[k] - p).squaredNorm();
      if (d > best_d) best_d = d, best = k;
    }
    return best;
  };
  const size_t a = farthest_from(ring[0]);
  const size_t b = farthest_from(ring[a]);
  if (a == b) return ring;  // every vertex in one place
  std::vector<char> keep(n, 0);
  keep[a] = keep[b] = 1;
  std::vector<std::pair<size_t, size_t>> stack = {{a, b}, {b, a}};
  while (!stack.empty()) {
    const auto [from, to] = stack.back();
    stack.pop_back();
    double best_d = -1;
    size_t best = from;
    for (size_t k = (from + 1) % n; k != to; k = (k + 1) % n) {
      const double d = SegmentDistance(ring[k], ring[from], ring[to]);
      if (d > best_d) best_d = d, best = k;
    }
    if (best != from && best_d > tolerance) {
      keep[best] = 1;
      stack.emplace_back(from, best);
      stack.emplace_back(best, to);
    }
  }
  if (std::count(keep.begin(), keep.end(), 1) < 3) {
    double best_d = -1;
    size_t best = a;
    for (size_t k = 0; k < n; ++k) {
      if (keep[k]) continue;
      const double d = SegmentDistance(ring[k], ring[a], ring[b]);
      if (d > best_d) best_d = d, best = k;
    }
    keep[best] = 1;
  }
  Ring out;
  for (size_t k = 0; k < n; ++k) {
    if (keep[k]) out.push_back(ring[k]);
  }
  return out;
}

Polygon Simplify(const Polygon& polygon, double tolerance) {
  Polygon out;
  out.outer = Simplify(polygon.outer, tolerance);
  for (const Ring& hole : polygon.holes) out.holes.push_back(Simplify(hole, tolerance));
  return Normalized(std::move(out));
}

}  // namespace form2fit::geometry
