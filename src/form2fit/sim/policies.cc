#include "form2fit/sim/policies.h"

#include <cmath>
#include <limits>
#include <algorithm>
#include <set>

#include <fmt/format.h>

#include "form2fit/common/error.h"
#include "form2fit/sim/suction_tool.h"

namespace form2fit::sim {
namespace g = geometry;

std::optional<Eigen::Vector3d> OracleSuctionPoint(const World& world, int object) {
  const kits::ObjectModel& type = world.object_type(object);
  const g::RigidTransform X_WO = world.ObjectPose(object);
  const Eigen::Vector3d preferred = X_WO * type.suction_point_O;
  if (SuctionSeal(world, preferred) == object) return type.suction_point_O;
  // Curved or partly covered tops: search the footprint for a patch that seals, nearest the
  // centroid first.
  constexpr double kStep = 0.003;  // metres between candidate points
  const g::Rect2 box = g::BoundingBox(type.footprint);
  std::vector<g::Point2> candidates;
  for (double x = box.x_min + kStep / 2; x < box.x_max; x += kStep)
    for (double y = box.y_min + kStep / 2; y < box.y_max; y += kStep)
      if (g::Contains(type.footprint, g::Point2(x, y))) candidates.emplace_back(x, y);
  std::sort(candidates.begin(), candidates.end(), [](const g::Point2& a, const g::Point2& b) { return a.norm() < b.norm(); });
  for (const g::Point2& c : candidates) {
    const Eigen::Vector3d above = X_WO * Eigen::Vector3d(c.x(), c.y(), type.height);
    const auto hit = world.CastDown(above.head<2>());
    if (!hit || hit->object != object) continue;
    const Eigen::Vector3d p_W(above.x(), above.y(), hit->z);
    if (SuctionSeal(world, p_W) == object) return X_WO.inverse() * p_W;
  }
  return std::nullopt;
}

robot::PickPlaceAction OracleAction(const World& world, int object, int kit, int slot) {
  const kits::ObjectModel& type = world.object_type(object);
  const g::RigidTransform X_WO = world.ObjectPose(object);
  const Eigen::Vector3d s_O = OracleSuctionPoint(world, object).value_or(type.suction_point_O);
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
  a.p_W = X_WO * s_O;
  a.theta = theta;
  const g::Pose2 X_target{X_WH.x, X_WH.y, g::YawOf(X_WO) + theta};
  const g::Point2 q = X_target * g::Point2(s_O.x(), s_O.y());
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
  for (int layer = 0; layer <= kits::kMaxLayer; ++layer) {
    int best_kit = -1, best_slot = -1, best_object = -1, best_tries = std::numeric_limits<int>::max();
    for (size_t k = 0; k < scene.kits.size(); ++k) {
      const kits::KitModel& kit = scene.kits[k];
      for (size_t s = 0; s < kit.slots.size(); ++s) {
        if (kit.slots[s].layer != layer || filled.count({int(k), int(s)})) continue;
        const int tries = attempts_[{int(k), int(s)}];
        if (tries >= best_tries) continue;
        const std::string key = kit.name + "/" + kit.objects[kit.slots[s].object].name;
        // Any unassembled object of this type that can be picked; prefer the one the slot was made for.
        int chosen = -1;
        for (int i = 0; i < world.num_objects(); ++i) {
          if (verdicts[i].success || world.object_type_key(i) != key || !OracleSuctionPoint(world, i)) continue;
          if (chosen < 0 || (scene.objects[i].kit == int(k) && scene.objects[i].slot == int(s))) chosen = i;
        }
        if (chosen < 0) continue;
        best_kit = int(k), best_slot = int(s), best_object = chosen, best_tries = tries;
      }
    }
    if (best_object >= 0) {
      ++attempts_[{best_kit, best_slot}];
      robot::PickPlaceAction a = OracleAction(world, best_object, best_kit, best_slot);
      if (place_noise_ > 0 || place_yaw_noise_ > 0) {
        // Land the object's centre d off the slot centre c, turned by e: the cup turns about
        // itself, so q' = c + d + R(e) (q - c).
        const g::Pose2 X_WH = SlotPoseW(scene, best_kit, best_slot);
        const Eigen::Vector2d c(X_WH.x, X_WH.y);
        const Eigen::Vector2d d(Uniform(rng, -place_noise_, place_noise_), Uniform(rng, -place_noise_, place_noise_));
        const double e = place_yaw_noise_ > 0 ? Uniform(rng, -place_yaw_noise_, place_yaw_noise_) : 0.0;
        a.theta += e;
        a.q_W.head<2>() = c + d + Eigen::Rotation2Dd(e) * (a.q_W.head<2>() - c);
      }
      return a;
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

std::unique_ptr<Policy> MakePolicy(const std::string& name, double place_noise, double place_yaw_noise) {
  if (name == "oracle") return std::make_unique<OraclePolicy>(place_noise, place_yaw_noise);
  if (name == "random") return std::make_unique<RandomPolicy>();
  throw InputError(fmt::format("--policy: unknown policy '{}' (known: oracle, random)", name));
}

}  // namespace form2fit::sim
