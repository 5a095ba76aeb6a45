#pragma once
/// The success test (DESIGN.md, "The simulated cell"; paper Sec. "Generalization to Novel
/// Settings"): an object is assembled when it rests in a slot made for its type, within 10 mm in
/// xy and 15 degrees in yaw modulo its declared symmetry, seated at the slot's depth (not on the
/// rim) and level.

#include <vector>

#include "form2fit/sim/world.h"

namespace form2fit::sim {

struct JudgeOptions {
  double max_xy_error = 0.010;           ///< metres.
  double max_yaw_error = 15 * M_PI / 180;  ///< radians, modulo symmetry.
  double max_seat_error = 0.004;         ///< metres between the object's bottom and the slot's seat.
  double max_tilt = 8 * M_PI / 180;      ///< radians between the object's +z and the world's.
  /// false (training kits): yaw is compared modulo the object's declared symmetry, which includes
  /// its markings, so a flipped tape runner fails (paper: "we count 180-degree flips as
  /// incorrectly assembled"). true (novel kits): modulo the outline's own symmetry, so any
  /// placement that physically fits counts.
  bool outline_symmetry = false;
};

/// How object i sits relative to the nearest slot of its type.
struct ObjectVerdict {
  bool success = false;
  int kit = -1, slot = -1;     ///< nearest slot of the object's type (or -1 if none).
  double xy_error = 0;         ///< metres.
  double yaw_error = 0;        ///< radians, modulo symmetry.
  double seat_error = 0;       ///< metres (signed: negative = lower than the seat).
  double tilt = 0;             ///< radians.
};

/// Judges one object. A slot already holding a successful object of lower index is not reused.
std::vector<ObjectVerdict> JudgeAll(const World& world, const JudgeOptions& options = {});

/// Fraction of objects judged successful.
double SuccessRate(const std::vector<ObjectVerdict>& verdicts);

}  // namespace form2fit::sim
