#include "form2fit/eval/runner.h"

#include <algorithm>
#include <chrono>

#include <fmt/format.h>

#include "form2fit/common/error.h"
#include "form2fit/common/version.h"
#include "form2fit/eval/cell.h"
#include "form2fit/perception/heightmap.h"

namespace form2fit::eval {

namespace fs = std::filesystem;

namespace {

/// The stand-in for a person seating a misplaced object: its own slot if no correctly placed
/// object holds it, else the first such free slot of its type; then the physics settles.
void Seat(sim::World& world, int object, const std::vector<sim::ObjectVerdict>& verdicts) {
  const sim::Scene& scene = world.scene();
  const sim::SceneObject& o = scene.objects.at(object);
  const int type = scene.kits[o.kit].slots[o.slot].object;
  auto taken = [&](int kit, int slot) {
    for (size_t i = 0; i < verdicts.size(); ++i)
      if (static_cast<int>(i) != object && verdicts[i].success && verdicts[i].kit == kit && verdicts[i].slot == slot) return true;
    return false;
  };
  int kit = o.kit, slot = o.slot;
  if (taken(kit, slot)) {
    for (size_t k = 0; k < scene.kits.size(); ++k)
      for (size_t s = 0; s < scene.kits[k].slots.size(); ++s)
        if (scene.kits[k].objects[scene.kits[k].slots[s].object].name == scene.kits[o.kit].objects[type].name && !taken(int(k), int(s))) {
          kit = int(k);
          slot = int(s);
        }
  }
  const geometry::Pose2 X = sim::SlotPoseW(scene, kit, slot);
  geometry::RigidTransform X_WO = geometry::RigidTransform::Identity();
  X_WO.translation() = Eigen::Vector3d(X.x, X.y, sim::SlotSeatZ(scene, kit, slot) + 0.001);
  X_WO.linear() = Eigen::AngleAxisd(X.yaw, Eigen::Vector3d::UnitZ()).toRotationMatrix();
  world.SetObjectPose(object, X_WO);
  world.Settle();
}

bool SamePlannerOptions(const planning::PlannerOptions& a, const planning::PlannerOptions& b) {
  return PlannerOptionsJson(a) == PlannerOptionsJson(b);
}

}  // namespace

Observation Observe(perception::Camera& camera, const geometry::Workspace& ws) {
  Observation obs{camera.Capture(), {}, ws};
  obs.heightmap = perception::ComputeHeightmap(obs.frame, ws);
  return obs;
}

TrialRecord RunTrial(sim::World& world, Policy& policy, perception::Camera& camera, robot::PickPlaceExecutor& executor,
                     const std::function<int()>& moved_object, const RunOptions& o, Rng& rng) {
  const geometry::Workspace ws(o.workspace);
  const sim::JudgeOptions judge = RunJudge(o);
  TrialRecord out;
  const int n = world.num_objects();
  out.placed.assign(n, -1);
  for (int i = 0; i < n; ++i) out.labels.push_back(sim::ObjectLabel(world.scene(), i));
  out.kit_poses = world.scene().X_WK;
  for (; out.actions < o.actions_per_object * n; ++out.actions) {
    if (std::count(out.placed.begin(), out.placed.end(), -1) == 0) break;
    Observation obs = Observe(camera, ws);
    std::string heightmap_files;
    if (!o.observations.empty()) {
      const std::string prefix = fmt::format("step_{:02d}", out.steps.size());
      perception::WriteHeightmap(o.observations, prefix, obs.heightmap);
      heightmap_files = (o.observations.parent_path().filename() / o.observations.filename() / prefix).string();
    }
    std::vector<geometry::RigidTransform> pose_before(n);
    for (int i = 0; i < n; ++i) pose_before[i] = world.ObjectPose(i);
    Decision d = policy.Decide(obs, rng);
    StepRecord step;
    step.plan = std::move(d.plan);
    step.plan_seconds = d.plan_seconds;
    step.action = d.action;
    step.planner_failure = d.planner_failure;
    step.heightmap = heightmap_files;
    out.plan_seconds += d.plan_seconds;
    if (!d.action) {
      out.planner_failures += d.planner_failure;
      out.steps.push_back(std::move(step));
      break;
    }
    const robot::PickPlaceResult r = executor.Execute(*d.action);
    policy.Feedback(r);
    step.sealed = r.suction_sealed;
    out.sealed += r.suction_sealed;
    step.object = r.suction_sealed ? moved_object() : -1;
    if (step.object >= 0) {
      const int obj = step.object;
      const auto verdicts = sim::JudgeAll(world, judge);
      const sim::ObjectVerdict& v = verdicts[obj];
      step.verdict = v;
      if (v.slot >= 0) {  // the turn and the place that would have been right (simulator diagnostics)
        const geometry::Pose2 slot = sim::SlotPoseW(world.scene(), v.kit, v.slot);
        // Of the turns that seat it under the symmetry the judge counts, the one nearest the
        // action's: a hexagon 20 degrees off is 20 degrees off, not 140.
        const kits::ObjectModel& type = world.object_type(obj);
        const double yaw_before = geometry::YawOf(pose_before[obj]);
        step.needed_turn = geometry::NearestEquivalentTurn(slot.yaw - yaw_before, d.action->theta,
                                                           judge.outline_symmetry ? type.outline_symmetry : type.symmetry);
        // Where the pick point lands when the object sits in the slot that way: the pick in the
        // object's frame before the action, carried to that pose.
        const Eigen::Vector2d pick_O = (pose_before[obj].inverse() * d.action->p_W).head<2>();
        const Eigen::Rotation2Dd slot_turn(yaw_before + *step.needed_turn);
        step.needed_place = Eigen::Vector2d(slot.x, slot.y) + slot_turn * pick_O;
        step.place_error_slot = slot_turn.inverse() * (d.action->q_W.head<2>() - *step.needed_place);
      }
      if (out.placed[obj] < 0) {
        out.placed[obj] = v.success ? 1 : 0;
        step.first_placement = true;
      }
      if (!v.success && o.intervene) {
        Seat(world, obj, verdicts);
        ++out.interventions;
        step.intervention = true;
      }
    }
    out.steps.push_back(std::move(step));
  }
  out.mujoco_warnings = world.WarningCount();
  return out;
}

TrialReport RunTrials(const std::vector<kits::KitModel>& kits, const PolicyFactory& make_policy, const RunOptions& o,
                      const std::function<void(int, int, double)>& progress) {
  if (o.trials < 1) throw InputError(fmt::format("--trials: must be >= 1, got {}", o.trials));
  if (o.trials_per_kit_pose < 1) throw InputError(fmt::format("--trials-per-kit-pose: must be >= 1, got {}", o.trials_per_kit_pose));
  if (o.actions_per_object < 1) throw InputError(fmt::format("--attempts: must be >= 1, got {}", o.actions_per_object));
  const auto t0 = std::chrono::steady_clock::now();
  Cell cell(kits, o);
  TrialReport report;
  for (const auto& k : kits) report.kit += (report.kit.empty() ? "" : ",") + k.name;
  report.seed = o.seed;
  report.trials = o.trials;
  report.sensor = perception::ToJson(o.camera.sensor);
  report.commit = BuildCommit();
  int successes = 0, placements = 0;
  for (int t = 0; t < o.trials; ++t) {
    if (cell.trial() != t) cell.Reset(t);  // the constructor started episode 0
    const std::unique_ptr<Policy> policy = make_policy(cell.world(), t);
    if (report.policy.empty()) report.policy = policy->name();
    RunOptions trial_options = o;
    if (!o.observations.empty()) trial_options.observations = o.observations / fmt::format("trial_{:03d}", t);
    TrialRecord record =
        RunTrial(cell.world(), *policy, cell.camera(), cell.tool(), [&] { return cell.tool().last_object(); }, trial_options, cell.rng());
    record.trial = t;
    successes += record.successes();
    placements += int(record.placed.size());
    report.per_trial.push_back(std::move(record));
    if (progress) progress(t + 1, o.trials, placements ? double(successes) / placements : 0.0);
  }
  report.config = {{"trials_per_kit_pose", o.trials_per_kit_pose},
                   {"novel", o.novel},
                   {"random_kit_pose", o.scene.random_kit_pose},
                   {"kit_yaw_range_deg", o.scene.kit_yaw_range * 180 / M_PI},
                   {"object_yaw_range_deg", o.scene.object_yaw_range * 180 / M_PI},
                   {"actions_per_object", o.actions_per_object},
                   {"intervene", o.intervene},
                   {"success", "each object's first placement, judged right after it"},
                   {"judge", sim::ToJson(RunJudge(o))},
                   {"workspace", geometry::ToJson(o.workspace)}};
  report.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  return report;
}

PolicyFactory ScriptedPolicyFactory(const std::string& name, double place_noise, double place_yaw_noise) {
  sim::MakePolicy(name);  // check the name and the noise before any work
  if (!(place_noise >= 0 && place_noise <= 0.050)) throw InputError(fmt::format("--place-noise-mm: must be in [0, 50], got {}", place_noise * 1e3));
  if (!(place_yaw_noise >= 0 && place_yaw_noise <= M_PI))
    throw InputError(fmt::format("--place-noise-deg: must be in [0, 180], got {}", place_yaw_noise * 180 / M_PI));
  return [=](const sim::World& world, int) -> std::unique_ptr<Policy> {
    return std::make_unique<ScriptedPolicy>(world, sim::MakePolicy(name, place_noise, place_yaw_noise));
  };
}

PolicyFactory Form2FitPolicyFactory(const nn::Model& model, const planning::PlannerOptions& planner, const fs::path& pictures) {
  return [&model, planner, pictures](const sim::World&, int trial) -> std::unique_ptr<Policy> {
    return std::make_unique<Form2FitPolicy>(model, planner, trial == 0 ? pictures : fs::path());
  };
}

std::string PlannerName(const planning::PlannerOptions& options) {
  for (const char* name : {"full", "paper"})
    if (SamePlannerOptions(options, planning::PlannerPreset(name))) return name;
  return "custom";
}

Json PlannerOptionsJson(const planning::PlannerOptions& p) {
  return {{"threshold_fraction", p.threshold_fraction},
          {"top_k", p.top_k},
          {"pick_top_k", p.pick_top_k},
          {"max_candidates", p.max_candidates},
          {"patch_radius", p.patch_radius},
          {"object_patch_radius_mm", p.object_patch_radius * 1e3},
          {"object_patch_stride_mm", p.object_patch_stride * 1e3},
          {"sub_bin_turn", p.sub_bin_turn},
          {"sub_pixel_place", p.sub_pixel_place},
          {"fine_search", p.fine_search},
          {"pose_fit", p.pose_fit},
          {"pose_fit_max_turn_deg", p.pose_fit_max_turn * 180 / M_PI},
          {"pose_fit_margin", p.pose_fit_margin},
          {"pose_fit_recess_mm", p.pose_fit_recess * 1e3},
          {"pose_fit_min_height_mm", p.pose_fit_min_height * 1e3},
          {"shape_fit", p.shape_fit},
          {"shape_turns", p.shape.turns},
          {"shape_margin_mm", p.shape.turn_margin * 1e3},
          {"shape_half_turn_margin_mm", p.shape.half_turn_margin * 1e3},
          {"shape_min_hole", p.shape.min_hole},
          {"shape_max_hole", p.shape.max_hole},
          {"pick_min_height_mm", p.pick_min_height * 1e3},
          {"pick_flat_radius_mm", p.pick_flat_radius * 1e3},
          {"pick_flat_fallback_radius_mm", p.pick_flat_fallback_radius * 1e3},
          {"pick_flatness_mm", p.pick_flatness * 1e3}};
}

}  // namespace form2fit::eval
