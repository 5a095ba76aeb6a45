#pragma once
/// Triangle meshes from files (Wavefront OBJ, STL) and what objects need from them: their footprint
/// on the table and convex collision pieces.

#include <filesystem>
#include <vector>

#include <Eigen/Core>
#include <Eigen/Geometry>

#include "form2fit/geometry/polygon.h"

namespace form2fit::geometry {

/// Vertices in metres (after scaling) and triangles as vertex indices.
struct TriangleMesh {
  std::vector<Eigen::Vector3d> vertices;
  std::vector<Eigen::Vector3i> triangles;
};

/// Reads .obj (every group and object; faces with any number of vertices are fan-triangulated;
/// materials, normals and texture coordinates ignored) or .stl (ASCII or binary), by extension,
/// case-insensitive. @throws InputError "PATH: ..." for a missing file, an unknown extension, a
/// parse error, no triangles, a face index out of range or a non-finite coordinate.
TriangleMesh ReadMesh(const std::filesystem::path& path);

/// Multiplies every vertex component-wise by scale.
void ScaleMesh(TriangleMesh& mesh, const Eigen::Vector3d& scale);
/// Adds offset to every vertex.
void TranslateMesh(TriangleMesh& mesh, const Eigen::Vector3d& offset);
Eigen::AlignedBox3d Bounds(const TriangleMesh& mesh);

/// The mesh's shadow on the xy plane: union of the projections of all non-degenerate triangles,
/// each ring simplified with Douglas-Peucker at `tolerance` metres. Holes that go all the way
/// through the part are kept.
PolygonSet Footprint(const TriangleMesh& mesh, double tolerance = 0.0005);

/// For each convex 2D piece, the points of the mesh surface inside the vertical prism over that
/// piece: vertices inside it plus the vertices of every triangle clipped to the prism
/// (Sutherland-Hodgman). Their convex hull is the collision piece, so a non-convex part collides
/// as itself up to the 2D partition. A piece with fewer than 4 points or no vertical extent comes
/// back empty (the caller skips it).
std::vector<std::vector<Eigen::Vector3d>> ClipToPrisms(const TriangleMesh& mesh,
                                                       const std::vector<Ring>& convex_pieces);

}  // namespace form2fit::geometry
