#pragma once
/// What is in the cell before physics starts: which kits where, which objects where. Sampling
/// follows the paper's protocols (Sec. "Evaluation"): kits anywhere in the kit half where they fit
/// with yaw within +-120 degrees (or fixed, as during collection), objects either seated in their
/// slots or anywhere in the object half with yaw within +-180 degrees, never interpenetrating.

#include <string>
#include <vector>

#include "form2fit/common/random.h"
#include "form2fit/geometry/workspace.h"
#include "form2fit/kits/kit_model.h"

namespace form2fit::sim {

/// One object instance: it belongs to slot `slot` of kit `kit` (its type is that slot's object).
struct SceneObject {
  int kit = 0;
  int slot = 0;
  geometry::Pose2 X_WO;  ///< planar pose; the object rests on the table or its seat.
  double z = 0;          ///< height of O (the object's bottom) in W, metres.
};

struct Scene {
  geometry::Workspace workspace;      ///< the table grid the scene was laid out on.
  std::vector<kits::KitModel> kits;
  std::vector<geometry::Pose2> X_WK;  ///< one per kit.
  std::vector<SceneObject> objects;
};

struct SceneOptions {
  bool random_kit_pose = true;           ///< false: kits at fixed poses (collection).
  /// Given kit poses (one per kit), used instead of sampling; each plate must lie inside the kit
  /// half and not overlap another.
  std::vector<geometry::Pose2> kit_poses;
  double kit_yaw_range = 120 * M_PI / 180;  ///< |yaw| limit for random kit poses, radians.
  bool objects_seated = false;           ///< true: objects start in their slots (disassembly).
  double object_yaw_range = M_PI;        ///< |yaw| limit for loose objects, radians.
  double gap = 0.01;                     ///< minimum clearance between loose footprints and half edges, metres.
  bool train_slots_only = false;         ///< only objects of the kits' train_slots.
  int max_tries = 2000;                  ///< rejection-sampling attempts per item.
};

/// Fixed kit poses: one kit at the kit half's centre, several spread in a grid, yaw 0.
/// @throws InputError if the kits do not fit side by side.
std::vector<geometry::Pose2> FixedKitPoses(const std::vector<kits::KitModel>& kits, const geometry::Workspace& ws);

/// Samples a scene. @throws InputError naming the kit or object that found no free pose, or a
/// given kit pose that leaves the kit half or overlaps another kit.
Scene SampleScene(const std::vector<kits::KitModel>& kits, const geometry::Workspace& ws, const SceneOptions& options, Rng& rng);

/// The pose of slot `slot` of kit `kit` in W (planar) and its seat height in W.
geometry::Pose2 SlotPoseW(const Scene& scene, int kit, int slot);
double SlotSeatZ(const Scene& scene, int kit, int slot);

/// Samples a free pose for one object's footprint in the object half, avoiding `occupied`
/// (footprints in W, already inflated by the caller's margin). Returns false if none was found.
bool SampleFreePose(const geometry::PolygonSet& footprint_O, const geometry::PolygonSet& occupied,
                    const geometry::Rect2& region, double yaw_range, double gap, int max_tries, Rng& rng,
                    geometry::Pose2* X_WO);

/// A name for object i of a scene in reports: "tape-runner/tape#0", prefixed "k1:" when the scene
/// has several kits.
std::string ObjectLabel(const Scene& scene, int i);

}  // namespace form2fit::sim
