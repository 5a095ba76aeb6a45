#include "form2fit/sim/scene.h"

#include <cmath>

#include <fmt/format.h>

#include "form2fit/common/error.h"

namespace form2fit::sim {
namespace {
namespace g = geometry;
/// Kits sampled at random keep this gap (metres) from each other and from the half's edges.
constexpr double kKitGap = 0.01;
/// Seated objects start this far (metres) above their seat so they settle without penetration.
constexpr double kDropHeight = 0.0005;

bool InsideRegion(const g::PolygonSet& shape, const g::Rect2& r, double gap) {
  const g::Rect2 b = g::BoundingBox(shape);
  return b.x_min >= r.x_min + gap && b.x_max <= r.x_max - gap && b.y_min >= r.y_min + gap && b.y_max <= r.y_max - gap;
}
}  // namespace

std::vector<g::Pose2> FixedKitPoses(const std::vector<kits::KitModel>& kits, const g::Workspace& ws) {
  const g::Rect2 half = ws.kit_half();
  std::vector<g::Pose2> poses;
  // Stack kits along y (the half's long side) in columns as needed, yaw 0.
  double x = half.x_min + kKitGap, y = half.y_min + kKitGap, col_width = 0;
  std::vector<std::pair<double, double>> corners;
  for (const auto& k : kits) {
    if (y + k.plate_depth > half.y_max - kKitGap) {
      x += col_width + kKitGap;
      y = half.y_min + kKitGap;
      col_width = 0;
    }
    if (x + k.plate_width > half.x_max - kKitGap || y + k.plate_depth > half.y_max - kKitGap)
      throw InputError(fmt::format("kits: {} kits do not fit side by side in the kit half", kits.size()));
    corners.emplace_back(x, y);
    y += k.plate_depth + kKitGap;
    col_width = std::max(col_width, k.plate_width);
  }
  // Centre the whole arrangement in the half.
  double min_x = 1e9, min_y = 1e9, max_x = -1e9, max_y = -1e9;
  for (size_t i = 0; i < kits.size(); ++i) {
    min_x = std::min(min_x, corners[i].first);
    min_y = std::min(min_y, corners[i].second);
    max_x = std::max(max_x, corners[i].first + kits[i].plate_width);
    max_y = std::max(max_y, corners[i].second + kits[i].plate_depth);
  }
  const double dx = half.center().x() - (min_x + max_x) / 2, dy = half.center().y() - (min_y + max_y) / 2;
  for (size_t i = 0; i < kits.size(); ++i)
    poses.push_back(g::Pose2{corners[i].first + kits[i].plate_width / 2 + dx, corners[i].second + kits[i].plate_depth / 2 + dy, 0});
  return poses;
}

bool SampleFreePose(const g::PolygonSet& footprint_O, const g::PolygonSet& occupied, const g::Rect2& region,
                    double yaw_range, double gap, int max_tries, Rng& rng, g::Pose2* X_WO) {
  for (int t = 0; t < max_tries; ++t) {
    const g::Pose2 X{Uniform(rng, region.x_min, region.x_max), Uniform(rng, region.y_min, region.y_max),
                     Uniform(rng, -yaw_range, yaw_range)};
    const g::PolygonSet placed = g::Transformed(footprint_O, X);
    if (!InsideRegion(placed, region, gap)) continue;
    if (!occupied.empty() && g::Area(g::Intersection(g::Offset(placed, gap), occupied)) > 0) continue;
    *X_WO = X;
    return true;
  }
  return false;
}

Scene SampleScene(const std::vector<kits::KitModel>& kits, const g::Workspace& ws, const SceneOptions& options, Rng& rng) {
  if (kits.empty()) throw InputError("scene: no kits given");
  if (!(options.kit_yaw_range >= 0 && options.kit_yaw_range <= M_PI))
    throw InputError(fmt::format("--kit-yaw-range: must be in [0, 180] degrees, got {}", options.kit_yaw_range * 180 / M_PI));
  Scene scene;
  scene.workspace = ws;
  scene.kits = kits;
  if (!options.kit_poses.empty()) {
    if (options.kit_poses.size() != kits.size())
      throw InputError(fmt::format("kit poses: {} given for {} kits", options.kit_poses.size(), kits.size()));
    g::PolygonSet occupied;
    for (size_t k = 0; k < kits.size(); ++k) {
      const g::Pose2& X = options.kit_poses[k];
      const g::PolygonSet plate = g::Transformed(g::PolygonSet{kits[k].PlateOutline()}, X);
      if (!InsideRegion(plate, ws.kit_half(), 0))
        throw InputError(fmt::format("kit '{}': pose ({:.1f} mm, {:.1f} mm, {:.1f} deg) puts the plate outside the kit half", kits[k].name,
                                     X.x * 1e3, X.y * 1e3, X.yaw * 180 / M_PI));
      if (g::Area(g::Intersection(plate, occupied)) > 0)
        throw InputError(fmt::format("kit '{}': pose ({:.1f} mm, {:.1f} mm, {:.1f} deg) overlaps another kit", kits[k].name, X.x * 1e3,
                                     X.y * 1e3, X.yaw * 180 / M_PI));
      occupied = g::Union(occupied, plate);
    }
    scene.X_WK = options.kit_poses;
  } else if (!options.random_kit_pose) {
    scene.X_WK = FixedKitPoses(kits, ws);
  } else {
    g::PolygonSet occupied;
    for (const auto& k : kits) {
      g::Pose2 X;
      if (!SampleFreePose({k.PlateOutline()}, occupied, ws.kit_half(), options.kit_yaw_range, kKitGap,
                          options.max_tries, rng, &X))
        throw InputError(fmt::format("kit '{}': no free pose in the kit half after {} tries ({} kits in the scene)", k.name,
                                     options.max_tries, kits.size()));
      occupied = g::Union(occupied, g::Transformed(g::PolygonSet{k.PlateOutline()}, X));
      scene.X_WK.push_back(X);
    }
  }
  g::PolygonSet occupied;
  for (size_t k = 0; k < kits.size(); ++k) {
    const auto& slots = options.train_slots_only ? kits[k].train_slots : [&] {
      std::vector<int> all;
      for (size_t i = 0; i < kits[k].slots.size(); ++i) all.push_back(int(i));
      return all;
    }();
    for (int s : slots) {
      SceneObject o;
      o.kit = int(k);
      o.slot = s;
      if (options.objects_seated) {
        o.X_WO = SlotPoseW(scene, int(k), s);
        o.z = SlotSeatZ(scene, int(k), s) + kDropHeight;
      } else {
        const auto& fp = kits[k].objects[kits[k].slots[s].object].footprint;
        if (!SampleFreePose(fp, occupied, ws.object_half(), options.object_yaw_range, options.gap, options.max_tries, rng, &o.X_WO))
          throw InputError(fmt::format("kit '{}' object '{}': no free pose in the object half after {} tries", kits[k].name,
                                       kits[k].objects[kits[k].slots[s].object].name, options.max_tries));
        occupied = g::Union(occupied, g::Transformed(fp, o.X_WO));
        o.z = kDropHeight;
      }
      scene.objects.push_back(o);
    }
  }
  return scene;
}

g::Pose2 SlotPoseW(const Scene& scene, int kit, int slot) { return scene.X_WK.at(kit) * scene.kits.at(kit).slots.at(slot).X_KH; }

double SlotSeatZ(const Scene& scene, int kit, int slot) { return scene.kits.at(kit).slots.at(slot).seat_z; }

std::string ObjectLabel(const Scene& scene, int i) {
  const SceneObject& o = scene.objects.at(i);
  const kits::KitModel& kit = scene.kits[o.kit];
  const std::string base = fmt::format("{}/{}#{}", kit.name, kit.objects[kit.slots[o.slot].object].name, o.slot);
  return scene.kits.size() > 1 ? fmt::format("k{}:{}", o.kit, base) : base;
}

}  // namespace form2fit::sim
