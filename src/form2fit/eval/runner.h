#pragma once
/// The one agent loop (paper, Sec. "Evaluation"): capture, heightmap, policy, pick-and-place,
/// judge, repeat; and the seeded trials of the paper's protocols (Table II "varying initial
/// conditions", Table III novel configurations, novel kits). It acts only through the camera and
/// executor interfaces (perception::Camera, robot::PickPlaceExecutor); the simulated World is used
/// for judging and for the paper's intervention (a misplaced object seated by hand).
/// `scene run` (oracle, random), `eval success` and `demo` (Form2Fit) all run through it.

#include <filesystem>
#include <functional>
#include <memory>
#include <string>
#include <vector>

#include "form2fit/eval/policy.h"
#include "form2fit/eval/trial_report.h"
#include "form2fit/perception/camera.h"
#include "form2fit/kits/kit_model.h"
#include "form2fit/sim/scene.h"
#include "form2fit/sim/sim_camera.h"
#include "form2fit/sim/success_judge.h"
#include "form2fit/sim/suction_tool.h"
#include "form2fit/sim/world.h"

namespace form2fit::eval {

/// The first seed of the held-out test seeds: seeds below are for development and tuning.
inline constexpr uint64_t kFirstTestSeed = 1000;

struct RunOptions {
  int trials = 40;
  int trials_per_kit_pose = 8;  ///< trial t uses kit pose t / this (40 = 5 kit poses x 8).
  uint64_t seed = kFirstTestSeed;
  /// Novel kits: yaw judged modulo the outline's symmetry (any placement that fits counts).
  bool novel = false;
  sim::SceneOptions scene;      ///< default: random kit poses (+-120 deg), objects +-180 deg.
  int actions_per_object = 2;   ///< action budget per trial = this x objects (failed suctions count).
  /// The paper's intervention: an object placed wrongly counts as a failure and is then seated in
  /// a free slot of its type by hand (here: set there and settled), so assembly goes on.
  bool intervene = true;
  sim::SimCameraOptions camera; ///< intrinsics, pose and the sensor profile.
  sim::JudgeOptions judge;
  sim::PhysicsOptions physics;
  sim::SuctionOptions suction;
  geometry::WorkspaceConfig workspace;
  /// When not empty: every observation's heightmap is written here, trial t's step s as
  /// `trial_TTT/step_SS_{gray,depth}.png` + `_depth.json` (perception::WriteHeightmap), and each
  /// StepRecord names its files (`eval success --out`, for `form2fit inspect`).
  std::filesystem::path observations;
};

/// Makes the policy of one trial on its freshly built world (trial index given).
using PolicyFactory = std::function<std::unique_ptr<Policy>(const sim::World& world, int trial)>;

/// The agent loop's view: a frame from `camera` and its heightmap on `ws`.
Observation Observe(perception::Camera& camera, const geometry::Workspace& ws);

/// One trial from the world's current state (settled, as Cell::Reset leaves it): until every
/// object was placed once, the policy stops, or the budget is spent.
TrialRecord RunTrial(sim::World& world, Policy& policy, perception::Camera& camera, robot::PickPlaceExecutor& executor,
                     const std::function<int()>& moved_object, const RunOptions& options, Rng& rng);

/// Seeded trials on `kits`: trial t samples its kit pose from MakeRng(seed, 1000000 + t /
/// trials_per_kit_pose), its objects from MakeRng(seed, t); the camera (noise, calibration) is
/// seeded seed * 7919 + t. The report's policy, seed, trials, sensor, config and commit are
/// filled; model and planner are the caller's. `progress(done, total, rate)` after each trial.
TrialReport RunTrials(const std::vector<kits::KitModel>& kits, const PolicyFactory& make_policy, const RunOptions& options,
                      const std::function<void(int, int, double)>& progress = {});

/// The factory for "oracle" or "random" (sim/policies.h), with the oracle's place noise.
/// @throws InputError for other names.
PolicyFactory ScriptedPolicyFactory(const std::string& name, double place_noise = 0, double place_yaw_noise = 0);

/// The factory for Form2Fit with `model` (must outlive the run) and the planner; trial 0's plans
/// are drawn into `pictures` when it is not empty.
PolicyFactory Form2FitPolicyFactory(const nn::Model& model, const planning::PlannerOptions& planner, const std::filesystem::path& pictures = {});

/// "full", "paper", or "custom" when `options` match neither preset.
std::string PlannerName(const planning::PlannerOptions& options);
/// Every planner setting, for reports.
Json PlannerOptionsJson(const planning::PlannerOptions& options);

}  // namespace form2fit::eval
