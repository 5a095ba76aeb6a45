#pragma once
/// Scripted policies for the cell (the Ravens idea: a task owns its oracle). The oracle reads the
/// simulator's ground truth and should fill every kit; the random policy picks anywhere in the
/// object half and places anywhere in the kit half. Neither is available on a real robot.

#include <map>
#include <memory>
#include <optional>
#include <string>

#include "form2fit/common/random.h"
#include "form2fit/robot/interfaces.h"
#include "form2fit/sim/success_judge.h"
#include "form2fit/sim/world.h"

namespace form2fit::sim {

class Policy {
 public:
  virtual ~Policy() = default;
  virtual std::string name() const = 0;
  /// The next pick-and-place, or nullopt when the policy considers the task done.
  virtual std::optional<robot::PickPlaceAction> Next(const World& world, Rng& rng) = 0;
};

/// Ground-truth assembly: fills the lowest unfilled layer first; picks each object at its
/// suction point and places it exactly on its slot, turning by the smallest angle its declared
/// symmetry allows. Within a layer it tries the slot it has tried least, so one object that will
/// not seat does not use up the whole budget.
class OraclePolicy : public Policy {
 public:
  /// @param place_noise      each place lands off the slot centre by up to this much in x and y
  ///                         (uniform), metres: how forgiving the cavities are to a planner's error.
  /// @param place_yaw_noise  and turned by up to this much (uniform), radians.
  explicit OraclePolicy(double place_noise = 0, double place_yaw_noise = 0)
      : place_noise_(place_noise), place_yaw_noise_(place_yaw_noise) {}
  std::string name() const override { return "oracle"; }
  std::optional<robot::PickPlaceAction> Next(const World& world, Rng& rng) override;

 private:
  std::map<std::pair<int, int>, int> attempts_;  // (kit, slot) -> actions spent on it
  double place_noise_, place_yaw_noise_;
};

/// Uniform picks on surfaces in the object half, uniform places in the kit half, uniform theta.
class RandomPolicy : public Policy {
 public:
  std::string name() const override { return "random"; }
  std::optional<robot::PickPlaceAction> Next(const World& world, Rng& rng) override;
};

/// A point on object `object`'s top, in O, where the suction tool seals now: its suction point
/// if that works, else the sealing point of a 3 mm grid over its footprint nearest its centre.
std::optional<Eigen::Vector3d> OracleSuctionPoint(const World& world, int object);

/// The action that moves object `object` from where it is into slot `slot` of kit `kit`.
robot::PickPlaceAction OracleAction(const World& world, int object, int kit, int slot);

/// "oracle" or "random"; the noise applies to the oracle (see OraclePolicy).
/// @throws InputError for other names.
std::unique_ptr<Policy> MakePolicy(const std::string& name, double place_noise = 0, double place_yaw_noise = 0);

}  // namespace form2fit::sim
