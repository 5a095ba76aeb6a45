#include "form2fit/geometry/shape_analysis.h"

#include <algorithm>
#include <cmath>
#include <limits>

#include <fmt/format.h>

#include "form2fit/common/error.h"
#include "form2fit/geometry/convex_decomposition.h"
#include "form2fit/geometry/polygon_detail.h"

namespace form2fit::geometry {

using detail::kBoundaryEps;
using detail::SegmentDistance;

int EstimateRotationalSymmetry(const PolygonSet& shape, double iou_threshold, int max_order) {
  if (max_order < 1) throw InputError(fmt::format("EstimateRotationalSymmetry: max_order: must be >= 1, got {}", max_order));
  if (!(iou_threshold > 0 && iou_threshold <= 1)) {
    throw InputError(fmt::format("EstimateRotationalSymmetry: iou_threshold: must be in (0, 1], got {}", iou_threshold));
  }
  const PolygonSet cleaned = Union(shape);
  const double area = Area(cleaned);
  if (!(area > 0)) throw InputError("EstimateRotationalSymmetry: shape has zero area");
  const Point2 c = Centroid(cleaned);
  const PolygonSet centred = Transformed(cleaned, Pose2{-c.x(), -c.y(), 0});
  int best = 1;
  bool all = true;
  for (int n = 2; n <= max_order; ++n) {
    const PolygonSet rotated = Transformed(centred, Pose2{0, 0, 2 * M_PI / n});
    // Rotation keeps the area, so the union is 2 A - intersection.
    const double inter = Area(Intersection(centred, rotated));
    const double iou = inter / (2 * area - inter);
    if (iou >= iou_threshold) {
      best = n;
    } else {
      all = false;
    }
  }
  return all && max_order > 1 ? 0 : best;
}

namespace {

// Distance to the boundary if p is inside (boundary included), else -1; one pass over the edges.
// Returns -1 early once the distance is known to be below `floor`: such a point cannot win.
double Clearance(const Polygon& polygon, const Point2& p, double floor = -1.0) {
  double dist = std::numeric_limits<double>::infinity();
  bool pruned = false;
  auto crossings = [&](const Ring& ring) {
    bool inside = false;
    const size_t n = ring.size();
    for (size_t i = 0, j = n - 1; i < n && !pruned; j = i++) {
      const Point2& a = ring[i];
      const Point2& b = ring[j];
      dist = std::min(dist, SegmentDistance(p, a, b));
      pruned = dist < floor;
      if ((a.y() > p.y()) != (b.y() > p.y()) && p.x() < a.x() + (p.y() - a.y()) * (b.x() - a.x()) / (b.y() - a.y())) {
        inside = !inside;
      }
    }
    return inside;
  };
  bool inside = crossings(polygon.outer);
  for (const Ring& hole : polygon.holes) inside = crossings(hole) ? false : inside;
  if (pruned) return -1.0;
  if (dist <= kBoundaryEps) return dist;
  return inside ? dist : -1.0;
}

}  // namespace

Point2 InteriorPoint(const Polygon& polygon, double resolution) {
  if (!(resolution > 0)) throw InputError(fmt::format("InteriorPoint: resolution: must be > 0, got {}", resolution));
  const Polygon p = Normalized(polygon);
  if (p.outer.size() < 3 || !(Area(p) > 0)) throw InputError("InteriorPoint: polygon has zero area");
  // Coarse grid at `resolution`, but at most kMaxCells per side so that large shapes stay cheap;
  // then one refinement at 1/kRefine of the coarse step around the best coarse point.
  constexpr int kMaxCells = 64;
  constexpr int kRefine = 8;
  const Rect2 box = BoundingBox(p);
  const double step = std::max(resolution, std::max(box.width(), box.height()) / kMaxCells);
  // Among points of (nearly) equal clearance, as along the middle of a rectangle, prefer the one
  // nearest the centroid: the score loses kCentrePull metres per metre away from it.
  constexpr double kCentrePull = 0.05;
  const Point2 centroid = Centroid(p);
  Point2 best = Point2::Zero();
  double best_d = -1, best_score = -std::numeric_limits<double>::infinity();
  const int nx = std::max(1, static_cast<int>(std::ceil(box.width() / step)));
  const int ny = std::max(1, static_cast<int>(std::ceil(box.height() / step)));
  for (int iy = 0; iy < ny; ++iy) {
    for (int ix = 0; ix < nx; ++ix) {
      const Point2 q(box.x_min + (ix + 0.5) * box.width() / nx, box.y_min + (iy + 0.5) * box.height() / ny);
      const double pull = kCentrePull * (q - centroid).norm();
      const double d = Clearance(p, q, std::max(0.0, best_score + pull));
      if (d > 0 && d - pull > best_score) best_score = d - pull, best_d = d, best = q;
    }
  }
  if (best_d < 0) {
    // Thinner than the grid: start from the centroid of the largest convex piece, which is inside.
    double best_area = -1;
    for (const Ring& piece : ConvexDecomposition(p)) {
      const double a = SignedArea(piece);
      if (a > best_area) best_area = a, best = Centroid(Polygon{piece, {}});
    }
    best_d = Clearance(p, best);
  }
  const double fine = step / kRefine;
  const Point2 centre = best;
  best_score = best_d - kCentrePull * (best - centroid).norm();
  for (int iy = -kRefine; iy <= kRefine; ++iy) {
    for (int ix = -kRefine; ix <= kRefine; ++ix) {
      const Point2 q = centre + fine * Point2(ix, iy);
      const double pull = kCentrePull * (q - centroid).norm();
      const double d = Clearance(p, q, std::max(0.0, best_score + pull));
      if (d > 0 && d - pull > best_score) best_score = d - pull, best_d = d, best = q;
    }
  }
  return best;
}

Point2 InteriorPoint(const PolygonSet& polygons, double resolution) {
  Point2 best = Point2::Zero();
  double best_d = -1;
  for (const Polygon& polygon : polygons) {
    if (!(Area(polygon) > 0)) continue;
    const Point2 q = InteriorPoint(polygon, resolution);
    const double d = Clearance(Normalized(polygon), q);
    if (d > best_d) best_d = d, best = q;
  }
  if (best_d < 0) throw InputError("InteriorPoint: shape has zero area");
  return best;
}

}  // namespace form2fit::geometry
