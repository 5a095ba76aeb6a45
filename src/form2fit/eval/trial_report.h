#pragma once
/// What the one agent loop (eval/runner.h) reports, typed, and its JSON in one place: every step,
/// every trial and the run, with the success rate, its Wilson interval over placements and the
/// configuration (sensor, planner, seed, commit). `scene run`, `eval success` and `demo` all print
/// this type.

#include <optional>
#include <string>
#include <tuple>
#include <vector>

#include "form2fit/common/json.h"
#include "form2fit/common/statistics.h"
#include "form2fit/geometry/transform.h"
#include "form2fit/robot/interfaces.h"
#include "form2fit/sim/success_judge.h"

namespace form2fit::eval {

/// One action of a trial.
struct StepRecord {
  Json plan;                       ///< the plan (learned policies), null otherwise.
  double plan_seconds = 0;
  std::optional<robot::PickPlaceAction> action;  ///< none: the policy stopped here.
  bool planner_failure = false;
  bool sealed = false;
  int object = -1;                 ///< the object the cell moved, -1 none.
  std::optional<sim::ObjectVerdict> verdict;  ///< of the moved object, right after the action.
  /// Radians: the turn that would have seated it (simulator diagnostics); of those equal under
  /// the symmetry the judge counts, the one nearest the action's.
  std::optional<double> needed_turn;
  /// Metres, world (x, y): where the pick point lands when the object sits in the verdict's slot
  /// (simulator diagnostics), and the action's place minus it in the slot's frame (x, y along the
  /// slot's own axes), the place error a turn cannot explain.
  std::optional<Eigen::Vector2d> needed_place, place_error_slot;
  bool first_placement = false;    ///< this action was the object's first placement (it counts).
  bool intervention = false;       ///< the object was then seated by hand.
  /// The observation's heightmap (RunOptions::observations): folder and prefix relative to that
  /// folder's parent, "observations/trial_000/step_00"; empty when not written.
  std::string heightmap;
};

/// One trial: objects, how each one's first placement went, and every step.
struct TrialRecord {
  int trial = 0;
  std::vector<geometry::Pose2> kit_poses;  ///< X_WK per kit.
  std::vector<std::string> labels;         ///< per object (sim::ObjectLabel).
  std::vector<int> placed;                 ///< per object: 1 first placement succeeded, 0 failed, -1 never placed.
  int actions = 0, sealed = 0, interventions = 0, planner_failures = 0;
  double plan_seconds = 0;
  int mujoco_warnings = 0;
  std::vector<StepRecord> steps;
  int successes() const;
};

/// A run of trials. Success (the paper's metric, Sec. "Evaluation"): the fraction of object
/// placements that end in a slot of the object's type (sim::JudgeAll right after the placement);
/// each object counts once, at its first placement (an object never moved counts as a failure);
/// a misplaced object is then seated by hand so that assembly goes on.
struct TrialReport {
  std::string protocol = "success";
  std::string kit, policy;
  std::string model;                    ///< model directory; empty for scripted policies.
  std::string planner;                  ///< "paper", "full" (or "custom"); empty for scripted policies.
  Json planner_options;                 ///< every planner setting; null for scripted policies.
  Json sensor;                          ///< the sensor profile (perception::ToJson).
  uint64_t seed = 0;
  int trials = 0;
  Json config;                          ///< protocol settings (kit poses, budget, judge, network).
  std::string commit;                   ///< the binary's commit (common/version.h).
  double seconds = 0;
  std::vector<TrialRecord> per_trial;

  int placements() const;               ///< objects over all trials.
  int successes() const;
  double success_rate() const;
  Interval ci95() const;                ///< Wilson, over placements.
  /// Per object label in first-seen order: (label, successes, placements).
  std::vector<std::tuple<std::string, int, int>> per_object() const;
  /// The whole report; `steps` false leaves out per-step records (shorter output).
  Json ToJson(bool steps = true) const;
};

/// Why a first placement failed, from a step's JSON (StepJson's keys: verdict, action, needed_turn_deg),
/// the rule of scripts/failure_modes.py: "ok"; the turn error (action minus needed, wrapped) above
/// 150 deg "half_turn", above 27 "other_turn", above 10 "one_bin" (a neighbouring bin of 20);
/// else "place" when the object is 5 mm or more off its slot, "seat" otherwise; "unknown"
/// without an action or the simulator's diagnostics. Every first placement's JSON carries it
/// ("failure_mode").
std::string FailureModeOf(const Json& step);

/// The ObjectVerdict in millimetres and degrees.
Json ToJson(const sim::ObjectVerdict& verdict);

}  // namespace form2fit::eval
