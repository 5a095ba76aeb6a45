#pragma once
/// Planar polygons with holes, in metres, and the operations kits and objects are built from:
/// measures, booleans and offsets (Clipper), ring operations. Convex pieces are
/// convex_decomposition.h, symmetry and interior points shape_analysis.h.
///
/// Conventions: a Ring is a closed loop of vertices without the closing repeat. Polygon::outer is
/// counter-clockwise and every hole clockwise after Normalized(); functions that return polygons
/// return them normalised. Clipper works on integers: coordinates are scaled by kClipperScale
/// (1e-7 m resolution), far below anything physical here.

#include <vector>

#include "form2fit/common/error.h"
#include "form2fit/geometry/transform.h"
#include "form2fit/geometry/workspace.h"

namespace form2fit::geometry {

using Ring = std::vector<Point2>;

struct Polygon {
  Ring outer;               ///< counter-clockwise after Normalized().
  std::vector<Ring> holes;  ///< clockwise after Normalized().
};
using PolygonSet = std::vector<Polygon>;

/// Integer scale used for Clipper: 1 unit = 1/kClipperScale metres.
inline constexpr double kClipperScale = 1e7;
/// Largest coordinate, metres, a polygon operation accepts (Clipper's range at kClipperScale is
/// 4.6e11 m; far beyond any kit). @throws GeometryError from the Boolean operations past it.
inline constexpr double kMaxCoordinate = 1e5;

/// A polygon operation that cannot run on its input: a point beyond kMaxCoordinate, or a
/// degenerate outline Clipper cannot resolve (its Execute fails). Input-driven, so an InputError;
/// callers that know the file add its name (kits::ObjectFromMesh, kits::ParseObject).
class GeometryError : public InputError {
 public:
  using InputError::InputError;
};

/// Twice-free signed area: positive for counter-clockwise rings, m^2.
double SignedArea(const Ring& ring);
/// Area of outer minus holes, m^2.
double Area(const Polygon& polygon);
double Area(const PolygonSet& polygons);
/// Area centroid (holes subtracted).
Point2 Centroid(const Polygon& polygon);
Point2 Centroid(const PolygonSet& polygons);
/// Orients outer CCW and holes CW; drops repeated consecutive vertices.
Polygon Normalized(Polygon polygon);
/// True if p is inside the outer ring and outside every hole (boundary counts as inside).
bool Contains(const Polygon& polygon, const Point2& p);
bool Contains(const PolygonSet& polygons, const Point2& p);
/// Distance from p to the nearest edge of any ring, metres (unsigned).
double DistanceToBoundary(const Polygon& polygon, const Point2& p);
Rect2 BoundingBox(const Polygon& polygon);
Rect2 BoundingBox(const PolygonSet& polygons);
/// Every vertex mapped through the planar pose.
Polygon Transformed(const Polygon& polygon, const Pose2& X);
PolygonSet Transformed(const PolygonSet& polygons, const Pose2& X);
/// A rectangle centred at the origin, CCW.
Polygon MakeRectangle(double width, double height);

/// Minkowski offset by delta metres (negative shrinks). Round joins (arc tolerance 0.1 mm)
/// unless miter is true (miter limit 3).
PolygonSet Offset(const PolygonSet& polygons, double delta, bool miter = false);
PolygonSet Union(const PolygonSet& a, const PolygonSet& b = {});
PolygonSet Difference(const PolygonSet& a, const PolygonSet& b);
PolygonSet Intersection(const PolygonSet& a, const PolygonSet& b);
/// Area of intersection / area of union; 0 when both are empty.
double IoU(const PolygonSet& a, const PolygonSet& b);

/// Offsets one ring by delta metres keeping its vertex count: every edge moves outward (away from
/// the area the ring encloses, whatever its orientation) by delta, vertices move to the
/// intersections of the moved edges (miter). Meant for small deltas (drafted cavity walls); the
/// caller must check that the result stays simple.
Ring MiterOffsetRing(const Ring& ring, double delta);

/// True if no two non-adjacent edges of the ring intersect.
bool IsSimple(const Ring& ring);

/// Douglas-Peucker simplification of a closed ring; keeps at least 3 vertices.
Ring Simplify(const Ring& ring, double tolerance);
Polygon Simplify(const Polygon& polygon, double tolerance);

}  // namespace form2fit::geometry
