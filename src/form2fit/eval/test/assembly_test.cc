#include "form2fit/eval/assembly.h"

#include <functional>

#include <gtest/gtest.h>

#include "form2fit/sim/trials.h"

namespace form2fit::eval {
namespace {

/// The shipped model of `kit` under the paper's protocol, 8 trials, seed 1, with the planner
/// options as `change` leaves them.
Json ShippedModelOn(const std::string& kit, const std::function<void(planning::PlannerOptions&)>& change = {}) {
  const std::filesystem::path dir = std::filesystem::path(FORM2FIT_SOURCE_DIR) / "models" / kit;
  const nn::Model model = nn::Model::Load(dir);
  SuccessOptions opt;
  opt.trials = 8;
  opt.seed = 1;
  if (change) change(opt.assembly.planner);
  return EvalSuccess(sim::LoadKits(kit), model, dir.string(), opt);
}

double Rate(const Json& report) { return report.at("success_rate").get<double>(); }

// End to end on the simplest kit (one tape runner): the shipped cpu-profile model, trained by the
// project's own commands (docs/RESULTS.md), assembles under the paper's protocol (random kit and
// object poses, flips are failures) far better than the random policy under the same protocol.
TEST(EvalSuccess, TheShippedTapeRunnerModelAssemblesBetterThanRandom) {
  const Json learned = ShippedModelOn("tape-runner");
  sim::TrialOptions to;
  to.trials = 8;
  to.seed = 1;
  const double ours = Rate(learned), chance = Rate(sim::RunTrials(sim::LoadKits("tape-runner"), "random", to));
  EXPECT_GE(ours, 0.375) << "8 trials, seed 1: 1.00 measured on 2026-12-16 (0.625 with the paper's planner)";
  EXPECT_GT(ours, chance + 0.25);
  EXPECT_EQ(learned.at("trials").get<int>(), 8);
  EXPECT_TRUE(learned.contains("commit"));
  EXPECT_TRUE(learned.contains("config"));

  // The whole-object pose fit against the hole and the shape fit (the defaults) turn the tape
  // runner right where the best pair alone (the paper's planner) leaves it off by a bin or two.
  const double best_pair = Rate(ShippedModelOn("tape-runner", [](planning::PlannerOptions& p) { p.pose_fit = p.shape_fit = false; }));
  EXPECT_GE(ours, best_pair + 0.25) << "8 trials, seed 1: 1.00 with the pose and shape fits, 0.625 without";
}

// The shape fit seats the floss box where the descriptors' pose, right to a network pixel and a
// rotation bin, leaves it on the rim (a 1.5 mm clearance).
TEST(EvalSuccess, TheShapeFitSeatsWhatThePoseFitLeavesOnTheRim) {
  const double ours = Rate(ShippedModelOn("black-floss"));
  const double without = Rate(ShippedModelOn("black-floss", [](planning::PlannerOptions& p) { p.shape_fit = false; }));
  EXPECT_GE(ours, without + 0.25) << "8 trials, seed 1: 1.00 with the shape fit, 0.625 without (2026-12-16)";
}

}  // namespace
}  // namespace form2fit::eval
