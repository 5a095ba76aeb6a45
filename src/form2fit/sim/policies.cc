#include "form2fit/sim/policies.h"

#include <cmath>
#include <set>

#include <fmt/format.h>

#include "form2fit/common/error.h"

namespace form2fit::sim {
namespace g = geometry;

robot::PickPlaceAction OracleAction(const World& world, int object, int kit, int slot) {
  const ObjectModel& type = world.object_type(object);
  const g::RigidTransform X_WO = world.ObjectPose(object);
  const g::Pose2 X_WH = SlotPoseW(world.scene(), kit, slot);
  // Smallest turn that brings the object onto the slot's yaw modulo its declared symmetry.
  double theta = g::WrapAngle(X_WH.yaw - g::YawOf(X_WO));
  if (type.symmetry == 0) {
    theta = 0;
  } else if (type.symmetry > 1) {
    const double period = 2 * M_PI / type.symmetry;
    theta = std::remainder(theta, period);
  }
  robot::PickPlaceAction a;
  a.p_W = X_WO * type.suction_point_O;
  a.theta = theta;
  const g::Pose2 X_target{X_WH.x, X_WH.y, g::YawOf(X_WO) + theta};
  const g::Point2 q = X_target * g::Point2(type.suction_point_O.x(), type.suction_point_O.y());
  a.q_W = Eigen::Vector3d(q.x(), q.y(), SlotSeatZ(world.scene(), kit, slot) + type.height);
  return a;
}

std::optional<robot::PickPlaceAction> OraclePolicy::Next(const World& world, Rng& rng) {
  const std::vector<ObjectVerdict> verdicts = JudgeAll(world);
  const Scene& scene = world.scene();
  std::set<std::pair<int, int>> filled;
  for (const auto& v : verdicts)
    if (v.success) filled.insert({v.kit, v.slot});
  // Lowest layer first: an upper slot rests on the objects of the layer below.
  for (int layer = 0; layer <= 8; ++layer) {
    for (size_t k = 0; k < scene.kits.size(); ++k) {
      const KitModel& kit = scene.kits[k];
      for (size_t s = 0; s < kit.slots.size(); ++s) {
        if (kit.slots[s].layer != layer || filled.count({int(k), int(s)})) continue;
        const std::string key = kit.name + "/" + kit.objects[kit.slots[s].object].name;
        // Any unassembled object of this type; prefer the one the slot was made for.
        int chosen = -1;
        for (int i = 0; i < world.num_objects(); ++i) {
          if (verdicts[i].success || world.object_type_key(i) != key) continue;
          if (chosen < 0 || (scene.objects[i].kit == int(k) && scene.objects[i].slot == int(s))) chosen = i;
        }
        if (chosen >= 0) return OracleAction(world, chosen, int(k), int(s));
      }
    }
  }
  return std::nullopt;
}

std::optional<robot::PickPlaceAction> RandomPolicy::Next(const World& world, Rng& rng) {
  const g::Rect2 objects = world.scene().workspace.object_half();
  const g::Rect2 kits = world.scene().workspace.kit_half();
  robot::PickPlaceAction a;
  const g::Point2 p(Uniform(rng, objects.x_min, objects.x_max), Uniform(rng, objects.y_min, objects.y_max));
  const auto hit = world.CastDown(p);
  a.p_W = Eigen::Vector3d(p.x(), p.y(), hit ? hit->z : 0.0);
  a.q_W = Eigen::Vector3d(Uniform(rng, kits.x_min, kits.x_max), Uniform(rng, kits.y_min, kits.y_max), 0.0);
  a.theta = Uniform(rng, -M_PI, M_PI);
  return a;
}

std::unique_ptr<Policy> MakePolicy(const std::string& name) {
  if (name == "oracle") return std::make_unique<OraclePolicy>();
  if (name == "random") return std::make_unique<RandomPolicy>();
  throw InputError(fmt::format("--policy: unknown policy '{}' (known: oracle, random)", name));
}

}  // namespace form2fit::sim
