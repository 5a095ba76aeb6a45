#include "form2fit/sim/success_judge.h"

#include <cmath>
#include <set>

namespace form2fit::sim {
namespace g = geometry;

std::vector<ObjectVerdict> JudgeAll(const World& world, const JudgeOptions& options) {
  const Scene& scene = world.scene();
  std::vector<ObjectVerdict> verdicts(world.num_objects());
  std::set<std::pair<int, int>> taken;
  for (int i = 0; i < world.num_objects(); ++i) {
    ObjectVerdict& v = verdicts[i];
    const ObjectModel& type = world.object_type(i);
    const std::string key = world.object_type_key(i);
    const g::RigidTransform X_WO = world.ObjectPose(i);
    const double yaw = g::YawOf(X_WO);
    const int order = options.outline_symmetry ? type.outline_symmetry : type.symmetry;
    double best = std::numeric_limits<double>::infinity();
    for (size_t k = 0; k < scene.kits.size(); ++k) {
      for (size_t s = 0; s < scene.kits[k].slots.size(); ++s) {
        const KitModel& kit = scene.kits[k];
        if (kit.name + "/" + kit.objects[kit.slots[s].object].name != key) continue;
        if (taken.count({int(k), int(s)})) continue;
        const g::Pose2 X_WH = SlotPoseW(scene, int(k), int(s));
        const double d = std::hypot(X_WO.translation().x() - X_WH.x, X_WO.translation().y() - X_WH.y);
        if (d >= best) continue;
        best = d;
        v.kit = int(k);
        v.slot = int(s);
        v.xy_error = d;
        v.yaw_error = g::YawErrorModuloSymmetry(yaw, X_WH.yaw, order);
        v.seat_error = X_WO.translation().z() - SlotSeatZ(scene, int(k), int(s));
        v.tilt = std::acos(std::clamp(X_WO.linear()(2, 2), -1.0, 1.0));
      }
    }
    v.success = v.slot >= 0 && v.xy_error <= options.max_xy_error && v.yaw_error <= options.max_yaw_error &&
                std::fabs(v.seat_error) <= options.max_seat_error && v.tilt <= options.max_tilt;
    if (v.success) taken.insert({v.kit, v.slot});
  }
  return verdicts;
}

double SuccessRate(const std::vector<ObjectVerdict>& verdicts) {
  if (verdicts.empty()) return 0;
  int n = 0;
  for (const auto& v : verdicts) n += v.success;
  return double(n) / double(verdicts.size());
}

}  // namespace form2fit::sim
