#pragma once
/// What a shape says about itself: its order of rotational symmetry and a point deep inside it.

#include "form2fit/geometry/polygon.h"

namespace form2fit::geometry {

/// The order n of rotational symmetry of a shape about its centroid: the largest n in
/// [1, max_order] such that rotating by 2*pi/n keeps IoU >= iou_threshold, or 0 ("continuous",
/// e.g. a disc) if every order up to max_order passes. 1 means no symmetry.
int EstimateRotationalSymmetry(const PolygonSet& shape, double iou_threshold = 0.97, int max_order = 12);

/// A point inside the polygon far from its boundary (pole of inaccessibility, found on a grid of
/// about `resolution` metres refined once): where a suction cup seals best on a flat extrusion.
Point2 InteriorPoint(const Polygon& polygon, double resolution = 0.001);
Point2 InteriorPoint(const PolygonSet& polygons, double resolution = 0.001);

}  // namespace form2fit::geometry
