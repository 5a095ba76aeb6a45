#pragma once
/// Triangulation of a polygon with holes by ear clipping (D. Eberly, "Triangulation by Ear
/// Clipping", 2002): each hole is joined to the outer boundary by a bridge to a vertex it can see,
/// which leaves one boundary loop, and ears (a convex vertex whose triangle holds no other vertex
/// of the loop) are cut from that loop until a triangle is left.

#include <array>
#include <vector>

#include "form2fit/geometry/polygon.h"

namespace form2fit::geometry {

/// Vertex indices of a triangle into the concatenation of the polygon's outer ring and its holes,
/// in order (outer first, then holes[0], holes[1], ...).
using Triangle = std::array<int, 3>;

/// The polygon's vertices in the order Triangle indices refer to: the outer ring, then each hole.
std::vector<Point2> TriangulationVertices(const Polygon& polygon);

/// Triangles covering the polygon, counter-clockwise, none of zero area, whose areas add up to
/// the polygon's. Rings may run either way round; straight-angle and repeated vertices are
/// allowed (they end up in no triangle). A hole must lie inside the outer ring and not touch
/// another hole. Degenerate input (self-crossing rings, a hole outside) still gives triangles
/// and terminates, but they need not cover the polygon exactly.
std::vector<Triangle> Triangulate(const Polygon& polygon);

}  // namespace form2fit::geometry
