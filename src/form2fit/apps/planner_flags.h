#pragma once
/// The planner's flags, declared once for every command that plans (`plan`, `eval success`,
/// `eval add-auc`, `demo`): `--planner paper|full` picks a preset (planning::PlannerPreset) and
/// each other flag, when given, overrides one setting of it.

#include <functional>
#include <string>
#include <utility>
#include <vector>

#include <CLI/CLI.hpp>

#include "form2fit/planning/planner.h"

namespace form2fit::apps {

class PlannerFlags {
 public:
  /// Declares --planner and, with `all`, the settings' flags on `app`.
  void Add(CLI::App* app, bool all = true);
  /// The preset with every given override. @throws InputError on a bad preset or value.
  planning::PlannerOptions Options() const;
  const std::string& planner() const { return planner_; }

 private:
  std::string planner_ = "full";
  planning::PlannerOptions given_ = planning::PlannerPreset("full");  // flag targets
  double flat_radius_mm_ = 0, shape_margin_mm_ = 0, half_turn_margin_mm_ = 0, patch_radius_mm_ = 0, pose_fit_max_turn_deg_ = 0, flat_fallback_radius_mm_ = 0;
  /// Each override flag and how it changes the preset when given.
  std::vector<std::pair<CLI::Option*, std::function<void(planning::PlannerOptions&)>>> overrides_;
};

/// The help text of --sensor (its value goes to perception::LoadSensorProfile).
std::string SensorFlagHelp();

}  // namespace form2fit::apps
