#include "form2fit/eval/trial_report.h"

#include <algorithm>
#include <cmath>
#include <tuple>
#include <map>

namespace form2fit::eval {
namespace {

constexpr double kMm = 1e3;
constexpr double kDeg = 180 / M_PI;

Json PointMm(const Eigen::Vector3d& p) { return {p.x() * kMm, p.y() * kMm, p.z() * kMm}; }

Json StepJson(const StepRecord& s) {
  Json j = {{"sealed", s.sealed}, {"object", s.object}};
  if (!s.plan.is_null()) j["plan"] = s.plan;
  if (s.plan_seconds > 0) j["plan_seconds"] = s.plan_seconds;
  if (s.action)
    j["action"] = {{"p_mm", PointMm(s.action->p_W)}, {"q_mm", PointMm(s.action->q_W)}, {"theta_deg", s.action->theta * kDeg}};
  if (s.planner_failure) j["planner_failure"] = true;
  if (s.verdict) {
    j["verdict"] = ToJson(*s.verdict);
    j["success"] = s.verdict->success;
  }
  if (s.needed_turn) j["needed_turn_deg"] = *s.needed_turn * kDeg;
  if (s.needed_place) j["needed_place_mm"] = {s.needed_place->x() * kMm, s.needed_place->y() * kMm};
  if (s.place_error_slot) j["place_error_slot_mm"] = {s.place_error_slot->x() * kMm, s.place_error_slot->y() * kMm};
  if (s.first_placement) j["first_placement"] = true;
  if (s.intervention) j["intervention"] = true;
  if (!s.heightmap.empty()) j["heightmap"] = s.heightmap;
  if (s.first_placement) j["failure_mode"] = FailureModeOf(j);
  return j;
}

}  // namespace

std::string FailureModeOf(const Json& step) {
  const Json verdict = step.value("verdict", Json::object());
  if (verdict.value("success", false)) return "ok";
  if (!step.contains("action") || !step.contains("needed_turn_deg") || !verdict.contains("xy_error_mm")) return "unknown";
  const double error = std::abs(geometry::WrapAngle((step["action"]["theta_deg"].get<double>() - step["needed_turn_deg"].get<double>()) / kDeg)) * kDeg;
  if (error > 150) return "half_turn";
  if (error > 27) return "other_turn";
  if (error > 10) return "one_bin";
  return verdict["xy_error_mm"].get<double>() >= 5 ? "place" : "seat";
}

Json ToJson(const sim::ObjectVerdict& v) {
  return {{"success", v.success},           {"kit", v.kit},
          {"slot", v.slot},                 {"xy_error_mm", v.xy_error * kMm},
          {"yaw_error_deg", v.yaw_error * kDeg}, {"seat_error_mm", v.seat_error * kMm},
          {"tilt_deg", v.tilt * kDeg},      {"sink_depth_mm", v.sink_depth * kMm},
          {"seat_tolerance_mm", v.seat_tolerance * kMm}};
}

int TrialRecord::successes() const { return int(std::count(placed.begin(), placed.end(), 1)); }

int TrialReport::placements() const {
  int n = 0;
  for (const auto& t : per_trial) n += int(t.placed.size());
  return n;
}

int TrialReport::successes() const {
  int n = 0;
  for (const auto& t : per_trial) n += t.successes();
  return n;
}

double TrialReport::success_rate() const {
  const int n = placements();
  return n ? double(successes()) / n : 0.0;
}

Interval TrialReport::ci95() const { return WilsonInterval(successes(), placements()); }

std::vector<std::tuple<std::string, int, int>> TrialReport::per_object() const {
  std::vector<std::tuple<std::string, int, int>> out;
  std::map<std::string, size_t> index;
  for (const auto& t : per_trial)
    for (size_t i = 0; i < t.labels.size(); ++i) {
      auto it = index.find(t.labels[i]);
      if (it == index.end()) {
        it = index.emplace(t.labels[i], out.size()).first;
        out.emplace_back(t.labels[i], 0, 0);
      }
      std::get<1>(out[it->second]) += t.placed[i] == 1;
      std::get<2>(out[it->second]) += 1;
    }
  return out;
}

Json TrialReport::ToJson(bool steps) const {
  int actions = 0, sealed = 0, interventions = 0, planner_failures = 0, warnings = 0;
  double plan_seconds = 0;
  for (const auto& t : per_trial) {
    actions += t.actions;
    sealed += t.sealed;
    interventions += t.interventions;
    planner_failures += t.planner_failures;
    warnings += t.mujoco_warnings;
    plan_seconds += t.plan_seconds;
  }
  const Interval ci = ci95();
  Json j = {{"protocol", protocol},
            {"kit", kit},
            {"policy", policy},
            {"model", model.empty() ? Json(nullptr) : Json(model)},
            {"planner", planner.empty() ? Json(nullptr) : Json(planner)},
            {"sensor", sensor.is_object() ? sensor.value("name", "") : ""},
            {"seed", seed},
            {"held_out", seed >= 1000},
            {"trials", trials},
            {"success_rate", success_rate()},
            {"ci95", {ci.lo, ci.hi}},
            {"placements", placements()},
            {"successes", successes()},
            {"objects", placements()},
            {"actions", actions},
            {"suction_rate", actions ? double(sealed) / actions : 0.0},
            {"interventions", interventions},
            {"planner_failures", planner_failures},
            {"plan_seconds_mean", actions ? plan_seconds / actions : 0.0},
            {"mujoco_warnings", warnings},
            {"commit", commit},
            {"seconds", seconds}};
  j["per_object"] = Json::object();
  for (const auto& [label, s, n] : per_object()) j["per_object"][label] = double(s) / n;
  Json trials_json = Json::array();
  for (const auto& t : per_trial) {
    Json poses = Json::array();
    for (const auto& X : t.kit_poses) poses.push_back({X.x * kMm, X.y * kMm, X.yaw * kDeg});
    Json tj = {{"trial", t.trial},
               {"success_rate", t.placed.empty() ? 0.0 : double(t.successes()) / t.placed.size()},
               {"placed", t.placed},
               {"labels", t.labels},
               {"actions", t.actions},
               {"interventions", t.interventions},
               {"kit_poses_mm_deg", poses}};
    if (steps) {
      Json sj = Json::array();
      for (const auto& s : t.steps) sj.push_back(StepJson(s));
      tj["steps"] = sj;
    }
    trials_json.push_back(tj);
  }
  j["per_trial"] = trials_json;
  j["config"] = config;
  j["config"]["sensor"] = sensor;
  if (!planner_options.is_null()) j["config"]["planner"] = planner_options;
  return j;
}

}  // namespace form2fit::eval
