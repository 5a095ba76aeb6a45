#pragma once
/// The cell's suction tool, executing the paper's pick, orient and place primitive (Sec. "Suction
/// Module", "Place Module") on the simulated cell.
///
/// Pick: the cup descends along the vertical through p and stops at the first surface. It seals if
/// that surface is an object's, no more than `reach_below` under p, and near-flat over the whole
/// cup (every ray on the cup's rim hits the same object within `flatness` of the centre), and no
/// other object rests on the object. Transfer: the sealed object is lifted clear, rotated by theta
/// about the vertical through the cup and carried over q (free-space motion is kinematic). Place:
/// it is lowered in physics steps until it touches something, released, and the scene settles
/// under gravity; a slightly misaligned object slides in along drafted walls, a badly misaligned
/// one stays on the rim. The result is what an air-flow sensor and the arm would report.

#include <optional>

#include "form2fit/robot/interfaces.h"
#include "form2fit/sim/world.h"

namespace form2fit::sim {

struct SuctionOptions {
  double cup_radius = 0.004;      ///< metres (an 8 mm cup); the seal is checked on this circle.
  int rim_rays = 8;               ///< rays on the cup's rim.
  double flatness = 0.002;        ///< metres: max height difference over the cup for a seal.
  double reach_below = 0.01;      ///< metres: how far below p the cup may still meet a surface.
  double lower_speed = 0.1;       ///< m/s while lowering onto the target.
  double approach_clearance = 0.004;  ///< metres between the carried object and what is under it when lowering starts.
  double max_lower = 0.25;        ///< metres: give up lowering (and drop) after this descent.
};

/// Which object a suction at p_W would seal on, or nullopt (the air-flow sensor's answer).
std::optional<int> SuctionSeal(const World& world, const Eigen::Vector3d& p_W, const SuctionOptions& options = {});

class SuctionTool : public robot::PickPlaceExecutor {
 public:
  /// @param world  must outlive the tool.
  explicit SuctionTool(World& world, const SuctionOptions& options = {});
  robot::PickPlaceResult Execute(const robot::PickPlaceAction& action) override;
  /// Object moved by the last Execute, or -1.
  int last_object() const { return last_object_; }

 private:
  World& world_;
  SuctionOptions options_;
  int last_object_ = -1;
};

}  // namespace form2fit::sim
