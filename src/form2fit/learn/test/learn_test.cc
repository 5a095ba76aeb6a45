#include "form2fit/learn/learn.h"

#include <stdexcept>

#include <gtest/gtest.h>
#include <opencv2/core.hpp>

#include "form2fit/common/error.h"
#include "form2fit/common/json.h"
#include "form2fit/data/test/test_heightmaps.h"
#include "form2fit/geometry/workspace.h"
#include "form2fit/nn/model.h"
#include "form2fit/perception/heightmap.h"
#include "form2fit/planning/planner.h"

namespace form2fit::learn {
namespace {

namespace fs = std::filesystem;

fs::path FreshDir(const std::string& name) {
  const fs::path dir = fs::temp_directory_path() / ("form2fit_learn_" + name);
  fs::remove_all(dir);
  return dir;
}

/// A small run: a few sequences, a few steps per network, checkpoints every 3 steps, no trials.
LearnOptions Tiny() {
  LearnOptions o;
  o.sequences = 3;
  o.seed = 5;
  o.workers = 1;
  o.steps = 5;
  o.checkpoint_every = 3;
  o.eval_trials = 0;
  o.threads = 1;
  o.progress = false;
  return o;
}

/// Every network's output on one fixed heightmap half, as one vector.
std::vector<float> Fingerprint(const fs::path& model_dir) {
  const nn::Model m = nn::Model::Load(model_dir);
  const geometry::Workspace ws{geometry::WorkspaceConfig{}};
  perception::Heightmap half;
  half.gray = cv::Mat::zeros(ws.rows(), ws.half_cols(), CV_8UC1);
  half.height = cv::Mat::zeros(ws.rows(), ws.half_cols(), CV_32FC1);
  half.height(cv::Rect(40, 40, 30, 20)).setTo(0.02f);
  half.gray(cv::Rect(40, 40, 30, 20)).setTo(150);
  std::vector<float> all;
  for (const cv::Mat& x : {m.SuctionLogits(half), m.PlaceLogits(half)}) all.insert(all.end(), x.begin<float>(), x.end<float>());
  const nn::DescriptorMap d = m.ObjectDescriptors(half);
  all.insert(all.end(), d.data.begin(), d.data.end());
  return all;
}

TEST(Learn, AKilledRunContinuesToTheSameModelAndOtherOptionsAreRefused) {
  nn::SetThreads(1);
  const auto kit = kits::LoadKits("tape-runner").at(0);
  const fs::path whole = FreshDir("whole"), killed = FreshDir("killed");
  const Json state = Learn(kit, "tape-runner", whole, Tiny());
  EXPECT_EQ(state["stages"]["collect"]["sequences"], 3);
  for (const char* net : {"suction", "place", "matching"}) EXPECT_EQ(state["stages"]["train"]["per_net"][net]["steps"], 5) << net;
  for (const char* f : {"model.json", "suction.pt", "place.pt", "matching.pt", "learn.json", "data/manifest.json"})
    EXPECT_TRUE(fs::exists(whole / f)) << f;

  // Killed two steps into the place network (suction done, no place checkpoint yet), then again
  // right after place's checkpoint at step 3; the third run finishes from there.
  LearnOptions kill = Tiny();
  kill.abort_after_train_steps = 7;
  EXPECT_THROW(Learn(kit, "tape-runner", killed, kill), std::runtime_error);
  EXPECT_TRUE(fs::exists(killed / "suction.pt"));
  EXPECT_FALSE(fs::exists(killed / "model.json"));
  kill.abort_after_train_steps = 3;
  EXPECT_THROW(Learn(kit, "tape-runner", killed, kill), std::runtime_error);
  EXPECT_TRUE(fs::exists(killed / "checkpoint" / "place_step000003.pt"));
  Learn(kit, "tape-runner", killed, Tiny());
  EXPECT_EQ(Fingerprint(whole), Fingerprint(killed));

  LearnOptions other = Tiny();
  other.sequences = 4;
  try {
    Learn(kit, "tape-runner", killed, other);
    ADD_FAILURE() << "a run with other options went on";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("options.sequences"), std::string::npos) << e.what();
  }
}

// The whole pipeline on 3 mm cells instead of 2 mm: the data, the model and the evaluation
// record that grid, the trials run on it, and the model refuses a heightmap of the default grid.
TEST(Learn, AKitRunsEndToEndAtAnotherPixelSize) {
  nn::SetThreads(1);
  const geometry::WorkspaceConfig grid = geometry::WorkspaceAtPixelSize(0.003);
  const auto kit = kits::LoadKits("tape-runner", geometry::Workspace(grid)).at(0);
  const fs::path out = FreshDir("grid3");
  LearnOptions o = Tiny();
  o.workspace = grid;
  o.eval_trials = 1;
  const Json state = Learn(kit, "tape-runner", out, o);
  const Json manifest = ReadJsonFile(out / "data" / "manifest.json");
  EXPECT_EQ(manifest["workspace"]["rows"], 240);
  EXPECT_EQ(manifest["workspace"]["cols"], 304);
  EXPECT_DOUBLE_EQ(manifest["workspace"]["pixel_size_mm"].get<double>(), 3.0);
  const nn::Model model = nn::Model::Load(out);
  EXPECT_TRUE(geometry::SameGrid(model.info().workspace, grid));
  const Json evaluation = ReadJsonFile(out / "evaluation.json");
  for (const char* planner : {"paper", "full"}) {
    EXPECT_EQ(evaluation[planner]["config"]["workspace"], geometry::ToJson(grid)) << planner;
    EXPECT_EQ(evaluation[planner]["trials"], 1) << planner;
    EXPECT_GT(evaluation[planner]["actions"].get<int>(), 0) << planner;
  }
  EXPECT_TRUE(state["stages"].contains("evaluate"));

  const geometry::Workspace fine, coarse(grid);
  const perception::Heightmap on_default = data::testing::Empty(fine);
  try {
    planning::PlanStep(model, on_default, fine);
    ADD_FAILURE() << "a model of 3 mm cells planned on 2 mm cells";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("trained on 240 x 304 cells of 3 mm"), std::string::npos) << e.what();
  }
  const planning::Plan plan = planning::PlanStep(model, data::testing::Empty(coarse), coarse);
  EXPECT_EQ(plan.suction_logits.cols * model.info().network.downsample, coarse.half_cols());
}

// A budget without --steps: the matching network's step count is the budget's (the profile's
// times kBudgetMatchingStepsFactor at most), and a budget spent before training starts ends every
// network at its first checkpoint.
TEST(Learn, ABudgetWithoutStepsLeavesTheMatchingNetworksStepsToTheBudget) {
  nn::SetThreads(1);
  const auto kit = kits::LoadKits("tape-runner").at(0);
  const fs::path out = FreshDir("budget");
  LearnOptions o = Tiny();
  o.steps = 0;
  o.minutes = 1e-6;
  const Json state = Learn(kit, "tape-runner", out, o);
  for (const char* net : {"suction", "place", "matching"}) {
    EXPECT_EQ(state["stages"]["train"]["per_net"][net]["steps"], o.checkpoint_every) << net;
    EXPECT_TRUE(state["stages"]["train"]["per_net"][net]["stopped_early"].get<bool>()) << net;
  }
  const Json model = ReadJsonFile(out / "model.json");
  const int profile_steps = model["training"]["options"]["steps"].get<int>();
  EXPECT_EQ(profile_steps, 600);
  EXPECT_EQ(model["training"]["options"]["matching_steps"], kBudgetMatchingStepsFactor * profile_steps);
}

TEST(Learn, TestSeedsAreRefusedForTraining) {
  LearnOptions o = Tiny();
  o.seed = 1000;
  const auto kit = kits::LoadKits("tape-runner").at(0);
  EXPECT_THROW(Learn(kit, "tape-runner", FreshDir("seed"), o), InputError);
}

}  // namespace
}  // namespace form2fit::learn
