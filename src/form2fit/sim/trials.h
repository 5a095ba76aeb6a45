#pragma once
/// Running a scripted policy in the cell for several seeded trials and reporting success the way
/// the paper does: mean per-object success over trials (Sec. "Generalization to Novel Settings").

#include <functional>
#include <string>
#include <vector>

#include "form2fit/common/json.h"
#include "form2fit/sim/policies.h"
#include "form2fit/sim/scene.h"
#include "form2fit/sim/suction_tool.h"

namespace form2fit::sim {

struct TrialOptions {
  int trials = 5;
  uint64_t seed = 0;
  SceneOptions scene;        ///< default: random kit poses, loose objects.
  int actions_per_object = 2;  ///< action budget per trial = this x number of objects.
  double place_noise = 0;      ///< oracle place error, metres (OraclePolicy).
  double place_yaw_noise = 0;  ///< oracle place yaw error, radians.
  JudgeOptions judge;
  PhysicsOptions physics;
  SuctionOptions suction;
};

struct TrialOutcome {
  std::vector<ObjectVerdict> verdicts;  ///< one per object, judged at the end.
  int actions = 0;
  int sealed = 0;  ///< actions whose suction sealed.
};

/// One trial in an existing world: asks the policy until it stops or the budget is spent.
TrialOutcome RunTrial(World& world, Policy& policy, Rng& rng, int max_actions, const SuctionOptions& suction = {},
                      const JudgeOptions& judge = {});

/// Seeded trials of `policy` on `kits`; trial t uses MakeRng(seed, t) for its scene and actions.
/// The JSON has "success_rate", "trials", "per_object" (name -> rate), "per_trial", "suction_rate",
/// "mujoco_warnings" (physics trouble: full contact buffers, instability) and the configuration.
/// `progress` (may be empty) is called after each trial with (done, total).
Json RunTrials(const std::vector<KitModel>& kits, const std::string& policy, const TrialOptions& options,
               const std::function<void(int, int)>& progress = {});

/// A name for object i of a scene in reports: "tape-runner/tape#0", prefixed "k1:" when the scene
/// has several kits.
std::string ObjectLabel(const Scene& scene, int i);

}  // namespace form2fit::sim
