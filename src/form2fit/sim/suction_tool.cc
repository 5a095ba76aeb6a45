#include "form2fit/sim/suction_tool.h"

#include <cmath>
#include <mujoco/mujoco.h>

#include "form2fit/geometry/polygon.h"
#include "form2fit/geometry/workspace.h"

namespace form2fit::sim {
namespace {
namespace g = geometry;
/// Rays start this high (metres): above anything the cell holds.
constexpr double kRayTop = 1.0;
/// Grid spacing (metres) of the rays that find the highest surface under a carried object.
constexpr double kClearanceGrid = 0.004;
/// A contact whose normal is within ~60 degrees of vertical counts as "resting on".
constexpr double kRestingNormalZ = 0.5;
/// Penetration (metres) that counts as touching while lowering.
constexpr double kTouch = 1e-4;

/// The arm reaches the workspace the scene was laid out on.
bool InsideTable(const World& world, const Eigen::Vector3d& p) {
  const g::Rect2 b = world.scene().workspace.bounds();
  return std::isfinite(p.x()) && std::isfinite(p.y()) && std::isfinite(p.z()) && b.Contains(p.head<2>());
}

/// True if another object rests on object i (a contact whose normal points up from i).
bool Covered(const World& world, int i) {
  const mjModel* m = world.model();
  const mjData* d = world.data();
  const int b = world.object_body(i);
  for (int c = 0; c < d->ncon; ++c) {
    const mjContact& con = d->contact[c];  // only contacts within the margin are listed
    const int b1 = m->geom_bodyid[con.geom1], b2 = m->geom_bodyid[con.geom2];
    const double nz = con.frame[2];  // normal points from geom1 to geom2
    if (b1 == b && world.ObjectOfBody(b2) >= 0 && nz > kRestingNormalZ) return true;
    if (b2 == b && world.ObjectOfBody(b1) >= 0 && nz < -kRestingNormalZ) return true;
  }
  return false;
}

}  // namespace

std::optional<int> SuctionSeal(const World& world, const Eigen::Vector3d& p_W, const SuctionOptions& options) {
  if (!InsideTable(world, p_W)) return std::nullopt;
  const auto centre = world.CastDown(p_W.head<2>(), kRayTop);
  if (!centre || centre->object < 0) return std::nullopt;
  if (centre->z < p_W.z() - options.reach_below) return std::nullopt;
  for (int k = 0; k < options.rim_rays; ++k) {
    const double a = 2 * M_PI * k / options.rim_rays;
    const g::Point2 xy = p_W.head<2>() + options.cup_radius * g::Point2(std::cos(a), std::sin(a));
    const auto rim = world.CastDown(xy, kRayTop);
    if (!rim || rim->object != centre->object || std::fabs(rim->z - centre->z) > options.flatness) return std::nullopt;
  }
  if (Covered(world, centre->object)) return std::nullopt;
  return centre->object;
}

SuctionTool::SuctionTool(World& world, const SuctionOptions& options) : world_(world), options_(options) {}

robot::PickPlaceResult SuctionTool::Execute(const robot::PickPlaceAction& action) {
  last_object_ = -1;
  robot::PickPlaceResult result;
  if (!InsideTable(world_, action.q_W) || !std::isfinite(action.theta)) return result;
  const std::optional<int> sealed = SuctionSeal(world_, action.p_W, options_);
  if (!sealed) return result;
  const int i = *sealed;
  result.suction_sealed = true;
  last_object_ = i;

  // Transfer: rotate about the vertical through the cup, carry the cup from p to q.
  const g::RigidTransform X_WO = world_.ObjectPose(i);
  g::RigidTransform X_move = g::RigidTransform::Identity();
  X_move.linear() = Eigen::AngleAxisd(action.theta, Eigen::Vector3d::UnitZ()).toRotationMatrix();
  const Eigen::Vector3d p(action.p_W.x(), action.p_W.y(), 0), q(action.q_W.x(), action.q_W.y(), 0);
  X_move.translation() = q - X_move.linear() * p;
  g::RigidTransform X_target = X_move * X_WO;

  // Lowering starts with the object's lowest point just above the highest surface under it.
  const kits::ObjectModel& type = world_.object_type(i);
  double bottom = std::numeric_limits<double>::infinity();  // lowest point relative to O's height
  for (const auto& piece : type.pieces)
    for (const auto& v : piece) bottom = std::min(bottom, (X_target.linear() * v).z());
  const g::PolygonSet footprint_W =
      g::Transformed(type.footprint, g::Pose2{X_target.translation().x(), X_target.translation().y(), g::YawOf(X_target)});
  const g::Rect2 box = g::BoundingBox(footprint_W);
  double under = 0;
  const int body = world_.object_body(i);
  for (double x = box.x_min; x <= box.x_max + 1e-9; x += kClearanceGrid)
    for (double y = box.y_min; y <= box.y_max + 1e-9; y += kClearanceGrid)
      if (auto hit = world_.CastDown(g::Point2(x, y), kRayTop, body)) under = std::max(under, hit->z);
  X_target.translation().z() = under + options_.approach_clearance - bottom;
  world_.SetObjectPose(i, X_target);

  // Lower in physics steps until contact, then release.
  mjData* d = world_.data();
  const mjModel* m = world_.model();
  mjtNum* qpos = d->qpos + m->jnt_qposadr[m->body_jntadr[body]];
  mjtNum* qvel = d->qvel + m->jnt_dofadr[m->body_jntadr[body]];
  const double dz = options_.lower_speed * m->opt.timestep;
  const Eigen::Quaterniond q_target(X_target.rotation());
  double z = X_target.translation().z();
  for (double lowered = 0; lowered < options_.max_lower; lowered += dz) {
    // The cup holds the pose: only the height changes while it descends.
    z -= dz;
    const double pose[7] = {X_target.translation().x(), X_target.translation().y(), z, q_target.w(), q_target.x(), q_target.y(), q_target.z()};
    std::copy(pose, pose + 7, qpos);
    for (int k = 0; k < 6; ++k) qvel[k] = 0;
    qvel[2] = -options_.lower_speed;
    world_.Step();
    if (world_.Penetration(i) > kTouch) break;
  }
  result.released = true;
  world_.Settle();
  return result;
}

}  // namespace form2fit::sim
