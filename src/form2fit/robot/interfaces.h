#pragma once
/// What the rest of form2fit needs from a kitting cell, simulated or real: a camera that delivers
/// RGB-D frames and a pick-and-place executor for the suction primitive. The MuJoCo cell (sim/)
/// implements both; a file-backed camera (perception/) and, later, a real robot driver can too.

#include <Eigen/Core>

namespace form2fit::robot {

/// One suction pick-and-place: pick top-down at p_W, rotate by theta about +z, place at q_W.
struct PickPlaceAction {
  Eigen::Vector3d p_W = Eigen::Vector3d::Zero();  ///< pick point on the object surface, metres.
  Eigen::Vector3d q_W = Eigen::Vector3d::Zero();  ///< place point (x, y; z is found by lowering).
  double theta = 0;                               ///< rotation about +z during transfer, radians.
};

/// What the cell reports back, as a real cell's sensors would.
struct PickPlaceResult {
  bool suction_sealed = false;  ///< air-flow sensor: the cup held an object through the lift.
  bool released = false;        ///< the object was lowered to contact and let go.
};

class PickPlaceExecutor {
 public:
  virtual ~PickPlaceExecutor() = default;
  /// Executes one action. Unreachable or out-of-workspace points give suction_sealed = false.
  virtual PickPlaceResult Execute(const PickPlaceAction& action) = 0;
};

}  // namespace form2fit::robot
