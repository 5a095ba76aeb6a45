#pragma once
/// Polygons cut into convex pieces (exact, for kit plates) and into fewer, nearly convex ones
/// (for collision), and the convex hull.

#include <vector>

#include "form2fit/geometry/polygon.h"

namespace form2fit::geometry {

/// Splits a polygon (holes allowed) into convex, counter-clockwise, non-overlapping pieces whose
/// union is the polygon: ear-clipping triangulation (holes bridged to the outer ring), then
/// Hertel-Mehlhorn merging of triangles across diagonals while the result stays convex.
/// Collinear vertices are allowed. @throws InputError for rings with < 3 vertices or zero area.
std::vector<Ring> ConvexDecomposition(const Polygon& polygon);
std::vector<Ring> ConvexDecomposition(const PolygonSet& polygons);

/// Convex hull (Andrew's monotone chain), counter-clockwise, collinear points dropped.
Ring ConvexHull(std::vector<Point2> points);

/// Fewer, nearly convex pieces for collision: starts from ConvexDecomposition and greedily merges
/// two pieces that share an edge into their convex hull while the area the hull adds (outside
/// the polygon or over other pieces) stays below `tolerance` times the square root of the hull's
/// area, i.e. a sliver about `tolerance` metres deep along the hull, and no part of the hull lies
/// more than `tolerance` outside the polygon (so no sliver is deeper). Small concavities (a few
/// millimetres of wiggle in an animal's outline) then cost no extra pieces; real features (legs,
/// notches) keep theirs. Pieces are convex and counter-clockwise but may overlap slightly.
std::vector<Ring> ApproximateConvexDecomposition(const PolygonSet& polygons, double tolerance);

}  // namespace form2fit::geometry
