#pragma once
/// Closed-loop assembly with the learned networks and the paper's success protocol (Sec.
/// "Evaluation", Table II "varying initial conditions", Table III novel configurations, novel
/// kits): capture, heightmap, networks, planner, suction primitive, repeat.

#include <filesystem>
#include <functional>
#include <string>
#include <vector>

#include "form2fit/common/json.h"
#include "form2fit/nn/model.h"
#include "form2fit/planning/planner.h"
#include "form2fit/sim/kit_model.h"
#include "form2fit/sim/scene.h"
#include "form2fit/sim/sim_camera.h"
#include "form2fit/sim/success_judge.h"
#include "form2fit/sim/world.h"

namespace form2fit::eval {

struct AssemblyOptions {
  int actions_per_object = 2;  ///< action budget per trial = this x objects (failed suctions count).
  /// The paper's intervention: an object placed wrongly is counted as a failure and then seated in
  /// a free slot of its type by hand (here: set there and settled), and assembly goes on.
  bool intervene = true;
  planning::PlannerOptions planner;
  sim::SimCameraOptions camera;
  sim::JudgeOptions judge;
  std::filesystem::path pictures;  ///< if set: every step's plan and maps as PNG files here.
};

struct AssemblyOutcome {
  std::vector<int> placed;  ///< per object: 1 placed correctly, 0 placed wrongly, -1 never moved.
  int actions = 0, sealed = 0, interventions = 0, planner_failures = 0;
  double plan_seconds = 0;  ///< networks + planner, summed over the steps.
  Json steps = Json::array();  ///< per action: the plan, sealed, object, verdict.
};

/// Assembles the world's kits from its current state with the model until every object was
/// placed once, the planner finds nothing, or the budget is spent.
AssemblyOutcome Assemble(sim::World& world, const nn::Model& model, const AssemblyOptions& options, uint64_t camera_seed);

struct SuccessOptions {
  int trials = 20;
  int trials_per_kit_pose = 4;  ///< the paper: 5 random kit poses x 4 trials.
  uint64_t seed = 0;
  bool novel = false;           ///< novel kits: placements equal under the outline's symmetry count.
  sim::SceneOptions scene;      ///< default: random kit poses (+-120 deg), objects +-180 deg.
  AssemblyOptions assembly;
};

/// `eval success`: trials of closed-loop assembly; trial t uses MakeRng(seed, t) for its objects
/// and kit pose t / trials_per_kit_pose. The JSON has "success_rate" (mean per-object success),
/// "per_object", "trials", "per_trial", suction and planning figures, and the configuration.
Json EvalSuccess(const std::vector<sim::KitModel>& kits, const nn::Model& model, const std::string& model_dir, const SuccessOptions& options,
                 const std::function<void(int, int, double)>& progress = {});

}  // namespace form2fit::eval
