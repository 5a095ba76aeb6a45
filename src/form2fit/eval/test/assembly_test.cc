#include "form2fit/eval/assembly.h"

#include <gtest/gtest.h>

#include "form2fit/sim/trials.h"

namespace form2fit::eval {
namespace {

// End to end on the simplest kit (one tape runner): the shipped cpu-profile model, trained by the
// project's own commands (docs/RESULTS.md), assembles under the paper's protocol (random kit and
// object poses, flips are failures) far better than the random policy under the same protocol.
TEST(EvalSuccess, TheShippedTapeRunnerModelAssemblesBetterThanRandom) {
  const std::filesystem::path dir = std::filesystem::path(FORM2FIT_SOURCE_DIR) / "models" / "tape-runner";
  const nn::Model model = nn::Model::Load(dir);
  const std::vector<sim::KitModel> kits = sim::LoadKits("tape-runner");
  SuccessOptions opt;
  opt.trials = 8;
  opt.seed = 1;
  const Json learned = EvalSuccess(kits, model, dir.string(), opt);
  sim::TrialOptions to;
  to.trials = 8;
  to.seed = 1;
  const Json random = sim::RunTrials(kits, "random", to);
  const double ours = learned.at("success_rate").get<double>(), chance = random.at("success_rate").get<double>();
  EXPECT_GE(ours, 0.375) << "8 trials, seed 1: 1.00 measured on 2026-12-16 (0.625 with the paper's planner)";
  EXPECT_GT(ours, chance + 0.25);
  EXPECT_EQ(learned.at("trials").get<int>(), 8);
  EXPECT_TRUE(learned.contains("commit"));
  EXPECT_TRUE(learned.contains("config"));

  // The whole-object pose fit against the hole and the shape fit (the defaults) turn the tape
  // runner right where the best pair alone (the paper's planner) leaves it off by a bin or two.
  SuccessOptions paper = opt;
  paper.assembly.planner.pose_fit = false;
  paper.assembly.planner.shape_fit = false;
  const double best_pair = EvalSuccess(kits, model, dir.string(), paper).at("success_rate").get<double>();
  EXPECT_GE(ours, best_pair + 0.25) << "8 trials, seed 1: 1.00 with the pose and shape fits, 0.625 without";
}

// The shape fit seats the floss box where the descriptors' pose, right to a network pixel and a
// rotation bin, leaves it on the rim (a 1.5 mm clearance).
TEST(EvalSuccess, TheShapeFitSeatsWhatThePoseFitLeavesOnTheRim) {
  const std::filesystem::path dir = std::filesystem::path(FORM2FIT_SOURCE_DIR) / "models" / "black-floss";
  const nn::Model model = nn::Model::Load(dir);
  const std::vector<sim::KitModel> kits = sim::LoadKits("black-floss");
  SuccessOptions opt;
  opt.trials = 8;
  opt.seed = 1;
  const double ours = EvalSuccess(kits, model, dir.string(), opt).at("success_rate").get<double>();
  SuccessOptions pose_only = opt;
  pose_only.assembly.planner.shape_fit = false;
  const double without = EvalSuccess(kits, model, dir.string(), pose_only).at("success_rate").get<double>();
  EXPECT_GE(ours, without + 0.25) << "8 trials, seed 1: 1.00 with the shape fit, 0.625 without (2026-12-16)";
}

}  // namespace
}  // namespace form2fit::eval
