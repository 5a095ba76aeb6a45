#pragma once
/// The MuJoCo kitting cell: table, kits as static bodies built from convex pieces, objects as free
/// bodies. MuJoCo lives in sim/ and only here (DESIGN.md): its headers are included by sim/*.cc
/// alone, and the library links it privately. The model is generated as MJCF text
/// from a Scene and compiled in memory; the World owns mjModel and mjData.

#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "form2fit/geometry/transform.h"
#include "form2fit/sim/scene.h"

// MuJoCo's model and data types, declared as MuJoCo 2.2 does (mjmodel.h, mjdata.h), so that only
// sim/*.cc include MuJoCo; code outside sim that holds a World never sees its headers.
typedef struct mjModel_ mjModel;  // NOLINT(modernize-use-using): MuJoCo's own C declaration
typedef struct mjData_ mjData;    // NOLINT(modernize-use-using)

namespace form2fit::sim {

struct PhysicsOptions {
  double timestep = 0.002;      ///< seconds.
  double friction = 0.5;        ///< sliding friction of every geom.
  double table_gray = 0.15;     ///< intensity of the table, 0..1.
  double rest_speed = 0.004;    ///< m/s: an object moving slower than this (and turning slower than
                                ///< rest_spin) is at rest.
  double rest_spin = 0.08;      ///< rad/s.
  double max_settle_time = 1.5; ///< seconds of simulated time Settle() may use.
};

/// Render-group of geoms: 0 collision (and visible), 1 visual-only decals.
inline constexpr int kDecalGroup = 1;
/// The floor under the table (metres below the table's top): an object pushed or dropped off the
/// table's edge comes to rest there, as in a real cell, instead of falling for ever. The floor is
/// invisible (alpha 0): the camera and the label maps never draw it.
inline constexpr double kFloorDepth = 0.75;

class World {
 public:
  /// Builds and compiles the MuJoCo model of `scene` and places every object at its pose.
  /// @throws InputError with MuJoCo's message if the model does not compile.
  explicit World(Scene scene, const PhysicsOptions& options = {});
  ~World();
  World(const World&) = delete;
  World& operator=(const World&) = delete;

  const Scene& scene() const { return scene_; }
  const PhysicsOptions& options() const { return options_; }
  const mjModel* model() const { return model_.get(); }
  mjData* data() { return data_.get(); }
  const mjData* data() const { return data_.get(); }
  /// The generated MJCF (for debugging and `scene render`).
  const std::string& mjcf() const { return mjcf_; }

  int num_objects() const { return int(scene_.objects.size()); }
  /// The type of object i (its slot's object model).
  const kits::ObjectModel& object_type(int i) const;
  /// A key naming the object type across kits ("kitname/objectname"): slots with the same key accept it.
  std::string object_type_key(int i) const;
  /// X_WO of object i.
  geometry::RigidTransform ObjectPose(int i) const;
  /// Teleports object i (zero velocity) and recomputes positions and contacts.
  void SetObjectPose(int i, const geometry::RigidTransform& X_WO);
  /// Linear (m/s) and angular (rad/s) speed of object i.
  std::pair<double, double> ObjectSpeed(int i) const;
  int object_body(int i) const { return object_body_.at(i); }
  /// Object index of a body, or -1.
  int ObjectOfBody(int body) const;
  /// Deepest penetration (metres, >= 0) between object i and anything else; 0 if not touching.
  double Penetration(int i) const;

  void Step(int n = 1);
  /// Steps until every object is at rest or max_settle_time passed; returns simulated seconds.
  double Settle();

  /// First surface straight below (x, y), cast from height from_z. exclude_body is skipped.
  struct RayHit {
    double z = 0;       ///< height of the hit point, metres.
    int geom = -1;
    int body = -1;
    int object = -1;    ///< object index, or -1 for table and kits.
  };
  std::optional<RayHit> CastDown(const geometry::Point2& xy, double from_z = 1.0, int exclude_body = -1) const;

  /// Number of MuJoCo warnings raised so far (contact buffer full, instability, ...).
  int WarningCount() const;

 private:
  struct ModelDeleter { void operator()(mjModel* m) const; };  // mj_deleteModel
  struct DataDeleter { void operator()(mjData* d) const; };    // mj_deleteData

  Scene scene_;
  PhysicsOptions options_;
  std::string mjcf_;
  std::unique_ptr<mjModel, ModelDeleter> model_;
  std::unique_ptr<mjData, DataDeleter> data_;
  std::vector<int> object_body_;  // body id of each object
  std::vector<int> body_object_;  // object index of each body, -1 otherwise
};

/// The MJCF text for a scene (used by World; exposed for tests and debugging).
std::string BuildMjcf(const Scene& scene, const PhysicsOptions& options);

}  // namespace form2fit::sim
