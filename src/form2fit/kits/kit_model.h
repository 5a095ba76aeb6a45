#pragma once
/// Kit and object models: what a kit file (docs/KITS.md) describes, parsed, validated and in SI
/// units. A KitModel knows its geometry but nothing of MuJoCo; world.h turns it into bodies.

#include <filesystem>
#include <string>
#include <vector>

#include <Eigen/Core>

#include "form2fit/common/json.h"
#include "form2fit/geometry/mesh.h"
#include "form2fit/geometry/polygon.h"
#include "form2fit/geometry/workspace.h"

namespace form2fit::kits {

/// A flat gray decal on an object's top face, in O.
struct Marking {
  geometry::Polygon outline;
  double gray = 0.3;  ///< 0..1
};

/// One rigid object type: an extruded outline or a mesh, face-down on the table.
/// Frame O: origin at the footprint's area centroid, z = 0 at the bottom face.
struct ObjectModel {
  std::string name;
  geometry::PolygonSet footprint;  ///< in O, metres.
  double height = 0;               ///< metres.
  double gray = 0.8;               ///< top intensity, 0..1.
  int symmetry = 1;                ///< declared rotational order (markings included); 0 continuous.
  int outline_symmetry = 1;        ///< order of the footprint alone, estimated.
  double density = 600;            ///< kg/m^3.
  std::vector<Marking> markings;
  /// Convex collision pieces as point clouds in O (MuJoCo takes their hulls).
  std::vector<std::vector<Eigen::Vector3d>> pieces;
  /// Where the oracle seals: a flat point on the top face far from the edges, in O (z = height for
  /// extrusions, the mesh surface for meshes).
  Eigen::Vector3d suction_point_O = Eigen::Vector3d::Zero();
  std::string source;  ///< "outline" or the mesh path.
};

/// One cavity of a kit, cut for one object type.
struct SlotModel {
  int object = 0;           ///< index into KitModel::objects.
  geometry::Pose2 X_KH;     ///< slot pose in the kit frame (x, y metres; yaw radians).
  double depth = 0;         ///< cavity floor below the plate top, metres.
  int layer = 0;            ///< 0 rests on the floor; L > 0 rests on layer L-1 objects.
  double seat_z = 0;        ///< height of the seated object's bottom in K, metres (derived).
};

struct KitModel {
  std::string name;
  std::string description;
  std::filesystem::path path;  ///< the kit file it came from (empty when built in code).
  double plate_width = 0, plate_depth = 0, thickness = 0;  ///< metres; plate spans x, y, z.
  double plate_gray = 0.45;
  double clearance = 0.0015;  ///< metres, wall gap at the cavity floor.
  double draft = 0.004;       ///< metres, extra opening at the cavity top.
  std::vector<ObjectModel> objects;
  std::vector<SlotModel> slots;
  std::vector<int> train_slots;  ///< slots used in training (all by default).

  /// The cavity outline of a slot at its floor (footprint + clearance), in K.
  geometry::PolygonSet CavityFloorOutline(int slot) const;
  /// The cavity outline at the plate top (floor outline + draft), in K.
  geometry::PolygonSet CavityTopOutline(int slot) const;
  /// Plate rectangle in K.
  geometry::Polygon PlateOutline() const;
  /// Radius of the circle around K's origin that holds the plate at any yaw, metres.
  double BoundingRadius() const;
};

/// Largest size, metres, of a number in a kit file (plate, outline coordinates, slot offsets):
/// far beyond any kit (the kit half of the table is 464 x 720 mm, which the loader checks with
/// its own message), so a larger one is a corrupt file, refused by field before any geometry runs
/// on it. (Meshes are scaled first; ImportMesh refuses vertices beyond geometry::kMaxCoordinate.)
inline constexpr double kMaxKitExtent = 100.0;

/// Highest cavity layer a kit may have.
inline constexpr int kMaxLayer = 8;

/// Minimum wall between cavities of one layer and between a cavity and the plate edge, metres.
inline constexpr double kMinWall = 0.003;

/// Parses and validates a kit file; also checks that the kit fits the workspace's kit half.
/// @throws InputError listing every problem as "FILE: FIELD: problem".
KitModel LoadKit(const std::filesystem::path& path, const geometry::Workspace& workspace = geometry::Workspace());

/// Parses a kit from JSON already in memory; `context` names it in errors, `base_dir` resolves
/// relative shape and mesh paths.
KitModel ParseKit(const Json& json, const std::string& context, const std::filesystem::path& base_dir,
                  const geometry::Workspace& workspace = geometry::Workspace());

/// Builds an object type from its JSON entry (docs/KITS.md). @throws InputError.
ObjectModel ParseObject(const JsonField& json, const std::string& name, const std::filesystem::path& base_dir);

/// How a mesh file is brought into the object frame.
struct MeshImport {
  Eigen::Vector3d scale{1e-3, 1e-3, 1e-3};  ///< per-axis factor from file units to metres.
  char up = 'z';                            ///< the file's up axis ('x', 'y' or 'z'), turned to +z.
};

/// Reads a mesh, turns its up axis to +z and scales it (no re-centring).
/// @throws InputError naming the file, also for a vertex beyond geometry::kMaxCoordinate.
geometry::TriangleMesh ImportMesh(const std::filesystem::path& mesh_path, const MeshImport& import);

/// Builds an object type from a mesh (re-centred so that O is the footprint centroid at the bottom).
/// symmetry < 0 estimates it from the footprint. @throws InputError naming the file.
ObjectModel ObjectFromMesh(const std::string& name, const std::filesystem::path& mesh_path, const MeshImport& import,
                           double gray, int symmetry);

/// The kit library folder: $FORM2FIT_KITS if set, else DataDir()/kits (common/data_dir.h).
std::filesystem::path KitLibraryDir();
/// Names of the kits in the library, sorted.
std::vector<std::string> ListKits();
/// A library name ("fruits") or a path to a kit file. @throws InputError for unknown names.
std::filesystem::path ResolveKit(const std::string& name_or_path);
/// Resolves a comma list ("tape-runner,tape-runner,black-floss") and loads each kit.
std::vector<KitModel> LoadKits(const std::string& comma_list, const geometry::Workspace& workspace = geometry::Workspace());

/// The kit as JSON for `kits show --json` (metres -> millimetres as in kit files).
Json KitSummary(const KitModel& kit);

}  // namespace form2fit::kits
