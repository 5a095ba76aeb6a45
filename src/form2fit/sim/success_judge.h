#pragma once
/// The success test (DESIGN.md, "The simulated cell"; paper Sec. "Generalization to Novel
/// Settings"): an object is assembled when it rests in a slot made for its type, within 10 mm in
/// xy and 15 degrees in yaw modulo its declared symmetry, seated at the slot's depth (not on the
/// rim) and level. "Seated" is as strict as "in the cavity": an object with one end on the rim of
/// a cavity d deep lifts its bottom by about d / 2 and tilts by d over its length, so the seat
/// tolerance is a fraction of the depth the object sinks into (at most 2 mm) and the tilt limit is
/// 5 degrees. What the judge cannot see: whether the object touches the floor everywhere (a warped
/// or interpenetrating object is judged by its pose alone).

#include <vector>

#include "form2fit/common/json.h"
#include "form2fit/sim/world.h"

namespace form2fit::sim {

struct JudgeOptions {
  double max_xy_error = 0.010;           ///< metres.
  double max_yaw_error = 15 * M_PI / 180;  ///< radians, modulo symmetry.
  /// Seat tolerance: |seat_error| <= min(max_seat_error, max_seat_fraction_of_depth x sink depth),
  /// where the sink depth (SlotSinkDepth) is how far the seated object's bottom lies below the
  /// plate top. One end on the rim lifts the bottom's centre by about half the sink depth, so a
  /// quarter stays clear of that in the shallowest cavity (the key's 6 mm: 1.5 mm).
  double max_seat_error = 0.002;           ///< metres between the object's bottom and the slot's seat.
  double max_seat_fraction_of_depth = 0.25;  ///< of the slot's sink depth; must be > 0.
  double max_tilt = 5 * M_PI / 180;        ///< radians between the object's +z and the world's.
  /// false (training kits): yaw is compared modulo the object's declared symmetry, which includes
  /// its markings, so a flipped tape runner fails (paper: "we count 180-degree flips as
  /// incorrectly assembled"). true (novel kits): modulo the outline's own symmetry, so any
  /// placement that physically fits counts.
  bool outline_symmetry = false;
};

/// The options as they appear in run reports ("config.judge"), millimetres and degrees.
Json ToJson(const JudgeOptions& options);

/// How object i sits relative to the nearest slot of its type; enough to say why it failed.
struct ObjectVerdict {
  bool success = false;
  int kit = -1, slot = -1;     ///< nearest slot of the object's type (or -1 if none).
  double xy_error = 0;         ///< metres.
  double yaw_error = 0;        ///< radians, modulo symmetry.
  double seat_error = 0;       ///< metres (signed: negative = lower than the seat).
  double tilt = 0;             ///< radians.
  double sink_depth = 0;       ///< metres, the slot's SlotSinkDepth.
  double seat_tolerance = 0;   ///< metres, the bound |seat_error| was held to (SeatTolerance).
};

/// How deep a seated object sinks into its kit: the plate top minus the slot's seat, metres. For a
/// layer-0 slot this is the cavity's depth; for an upper-layer slot it is measured down to the
/// objects it rests on (the deodorants' upper layer: 70 - 48 = 22 mm, not its 30 mm cavity), the
/// wall its object actually has around it. Not positive where a seat is at or above the plate top.
double SlotSinkDepth(const kits::KitModel& kit, int slot);

/// The seat tolerance for a slot of this sink depth: min(max_seat_error, max_seat_fraction_of_depth
/// x sink_depth); max_seat_error where sink_depth <= 0 (there is no rim to rest on), metres.
double SeatTolerance(const JudgeOptions& options, double sink_depth);

/// Judges every object. A slot already holding a successful object of lower index is not reused.
/// @throws InputError "judge: FIELD: must be > 0, got ..." for every threshold in `options` that is not.
std::vector<ObjectVerdict> JudgeAll(const World& world, const JudgeOptions& options = {});

/// Fraction of objects judged successful.
double SuccessRate(const std::vector<ObjectVerdict>& verdicts);

}  // namespace form2fit::sim
