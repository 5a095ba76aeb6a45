#include "form2fit/sim/success_judge.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <set>

#include "form2fit/common/error.h"

namespace form2fit::sim {
namespace g = geometry;

namespace {

/// Every threshold must be positive, or nothing could pass; all problems are reported together.
void CheckOptions(const JudgeOptions& o) {
  ProblemList problems("judge");
  auto positive = [&](const char* field, double value, double scale, const char* unit) {
    if (!(value > 0)) problems.Add(field, fmt::format("must be > 0, got {}{}", value * scale, unit));
  };
  positive("max_xy_error", o.max_xy_error, 1e3, " mm");
  positive("max_yaw_error", o.max_yaw_error, 180 / M_PI, " deg");
  positive("max_seat_error", o.max_seat_error, 1e3, " mm");
  positive("max_seat_fraction_of_depth", o.max_seat_fraction_of_depth, 1, "");
  positive("max_tilt", o.max_tilt, 180 / M_PI, " deg");
  problems.ThrowIfAny();
}

}  // namespace

Json ToJson(const JudgeOptions& o) {
  return {{"max_xy_error_mm", o.max_xy_error * 1e3},
          {"max_yaw_error_deg", o.max_yaw_error * 180 / M_PI},
          {"max_seat_error_mm", o.max_seat_error * 1e3},
          {"max_seat_fraction_of_depth", o.max_seat_fraction_of_depth},
          {"max_tilt_deg", o.max_tilt * 180 / M_PI},
          {"outline_symmetry", o.outline_symmetry}};
}

double SlotSinkDepth(const kits::KitModel& kit, int slot) { return kit.thickness - kit.slots.at(slot).seat_z; }

double SeatTolerance(const JudgeOptions& options, double sink_depth) {
  if (!(sink_depth > 0)) return options.max_seat_error;
  return std::min(options.max_seat_error, options.max_seat_fraction_of_depth * sink_depth);
}

std::vector<ObjectVerdict> JudgeAll(const World& world, const JudgeOptions& options) {
  CheckOptions(options);
  const Scene& scene = world.scene();
  std::vector<ObjectVerdict> verdicts(world.num_objects());
  std::set<std::pair<int, int>> taken;
  for (int i = 0; i < world.num_objects(); ++i) {
    ObjectVerdict& v = verdicts[i];
    const kits::ObjectModel& type = world.object_type(i);
    const std::string key = world.object_type_key(i);
    const g::RigidTransform X_WO = world.ObjectPose(i);
    const double yaw = g::YawOf(X_WO);
    const int order = options.outline_symmetry ? type.outline_symmetry : type.symmetry;
    double best = std::numeric_limits<double>::infinity();
    for (size_t k = 0; k < scene.kits.size(); ++k) {
      for (size_t s = 0; s < scene.kits[k].slots.size(); ++s) {
        const kits::KitModel& kit = scene.kits[k];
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
        v.sink_depth = SlotSinkDepth(kit, int(s));
        v.seat_tolerance = SeatTolerance(options, v.sink_depth);
      }
    }
    v.success = v.slot >= 0 && v.xy_error <= options.max_xy_error && v.yaw_error <= options.max_yaw_error &&
                std::fabs(v.seat_error) <= v.seat_tolerance && v.tilt <= options.max_tilt;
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
