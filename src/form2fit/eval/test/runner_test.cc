#include "form2fit/eval/runner.h"

#include <algorithm>
#include <functional>

#include <fmt/format.h>
#include <gtest/gtest.h>

#include "form2fit/common/error.h"
#include "form2fit/perception/heightmap.h"
#include "form2fit/perception/sensor_profile.h"
#include "form2fit/perception/test/test_util.h"

namespace form2fit::eval {
namespace {

namespace fs = std::filesystem;
const std::filesystem::path kModels = std::filesystem::path(FORM2FIT_SOURCE_DIR) / "models";

/// The protocol with a realistic sensor, few trials, a development seed.
RunOptions Protocol(int trials, uint64_t seed) {
  RunOptions o;
  o.trials = trials;
  o.trials_per_kit_pose = 2;
  o.seed = seed;
  o.camera.sensor = perception::NamedSensorProfile("structured-light");
  return o;
}

// One runner: the oracle, the random policy and a shipped model report through the same type,
// by the same definition of success (each object's first placement), on the same scenes.
TEST(Runner, OracleRandomAndAShippedModelReportThroughOneType) {
  const auto kits = kits::LoadKits("tape-runner");
  const RunOptions o = Protocol(8, 7);
  const TrialReport oracle = RunTrials(kits, ScriptedPolicyFactory("oracle"), o);
  const TrialReport random = RunTrials(kits, ScriptedPolicyFactory("random"), o);
  const nn::Model model = nn::Model::Load(kModels / "tape-runner");
  const TrialReport learned = RunTrials(kits, Form2FitPolicyFactory(model, planning::PlannerPreset("full")), o);
  // The paper's planner places 55-80% of tape runners on development seeds: 24 trials make a
  // chance shortfall below the bound further down unlikely (8 trials gave 3 of 8 when the
  // sensor's noise values changed).
  const TrialReport paper = RunTrials(kits, Form2FitPolicyFactory(model, planning::PlannerPreset("paper")), Protocol(24, 7));
  for (const TrialReport* r : {&oracle, &random, &learned, &paper}) {
    EXPECT_EQ(r->placements(), int(r->per_trial.size())) << r->policy << ": one tape runner per trial";
    EXPECT_EQ(r->per_trial.size(), r == &paper ? 24u : 8u);
    EXPECT_EQ(r->per_trial[3].kit_poses[0].x, oracle.per_trial[3].kit_poses[0].x) << "the same scenes for every policy";
    const Json j = r->ToJson();
    EXPECT_EQ(j.at("sensor"), "structured-light");
    EXPECT_EQ(j.at("seed"), 7u);
    EXPECT_FALSE(j.at("held_out").get<bool>());
    EXPECT_EQ(j.at("ci95").size(), 2u);
    EXPECT_DOUBLE_EQ(j.at("success_rate").get<double>(), r->success_rate());
  }
  // The place diagnostics: the oracle places each pick point exactly where it lands in the slot.
  int diagnosed = 0;
  for (const auto& t : oracle.per_trial)
    for (const auto& s : t.steps)
      if (s.first_placement) {
        ASSERT_TRUE(s.needed_place && s.place_error_slot);
        EXPECT_LT(s.place_error_slot->norm(), 1e-4) << "trial " << t.trial;
        EXPECT_LT((*s.needed_place - s.action->q_W.head<2>()).norm(), 1e-4);
        ++diagnosed;
      }
  EXPECT_EQ(diagnosed, 8);
  EXPECT_EQ(oracle.policy, "oracle");
  EXPECT_EQ(learned.policy, "form2fit");
  EXPECT_DOUBLE_EQ(oracle.success_rate(), 1.0);
  EXPECT_LE(random.success_rate(), 0.125);
  // The shipped model, with either planner, far better than chance, so a broken agent loop, sensor
  // model, loss or planner shows here. Seed 7 was used to tune nothing. (Before the placement
  // cross-entropy the paper's planner measured 0.00 here: docs/RESULTS.md.)
  EXPECT_GE(learned.success_rate(), random.success_rate() + 0.5);
  EXPECT_GE(paper.success_rate(), random.success_rate() + 0.4) << "the learned part alone must carry the task";
  const Interval ci = learned.ci95();
  EXPECT_LE(ci.lo, learned.success_rate());
  EXPECT_GE(ci.hi, learned.success_rate());
}

TEST(Runner, EachObjectCountsOnceAtItsFirstPlacementAndMisplacedOnesAreSeated) {
  // An oracle that lands every object 25 mm off (beyond the judge's 10 mm): every first
  // placement fails and is followed by the paper's intervention, which seats it.
  const auto kits = kits::LoadKits("fruits");
  RunOptions o = Protocol(2, 3);
  const TrialReport r = RunTrials(kits, ScriptedPolicyFactory("oracle", 0.025, 0), o);
  EXPECT_EQ(r.placements(), 8);
  int first = 0;
  for (const auto& t : r.per_trial)
    for (const auto& s : t.steps) {
      first += s.first_placement;
      if (s.verdict && !s.verdict->success) {
        EXPECT_TRUE(s.intervention) << "a misplaced object is seated by hand";
      }
    }
  int placed_once = 0;
  for (const auto& t : r.per_trial)
    for (int p : t.placed) placed_once += p >= 0;
  EXPECT_EQ(first, placed_once) << "one first placement per object that was ever placed";
  EXPECT_GE(placed_once, 6) << "the budget of 2 actions per object reaches most of them";
  EXPECT_LE(r.success_rate(), 0.25) << "an off-centre landing of up to 25 mm rarely seats (the walls catch up to about 4 mm)";
}

// Every library kit and the paper's Table III configurations: the oracle (ground truth, so the
// sensor does not matter to it) fills them through the agent loop with the structured-light
// camera, the random policy does not, and the physics raises no warning.
class LibraryKit : public ::testing::TestWithParam<std::string> {};

TEST_P(LibraryKit, OracleFillsItAndRandomDoesNot) {
  const auto kits = kits::LoadKits(GetParam());
  RunOptions o = Protocol(2, 11);
  o.novel = GetParam().rfind("novel-", 0) == 0;
  const TrialReport oracle = RunTrials(kits, ScriptedPolicyFactory("oracle"), o);
  EXPECT_GE(oracle.success_rate(), 0.99) << oracle.ToJson(false).dump(1);
  EXPECT_EQ(oracle.ToJson(false).at("mujoco_warnings"), 0);
  const TrialReport random = RunTrials(kits, ScriptedPolicyFactory("random"), o);
  EXPECT_LE(random.success_rate(), 0.2) << random.ToJson(false).dump(1);
  EXPECT_EQ(random.ToJson(false).at("mujoco_warnings"), 0) << "random drops objects anywhere: the contact buffers must hold";
}

std::vector<std::string> LibraryAndConfigurations() {
  std::vector<std::string> all = kits::ListKits();
  all.push_back("tape-runner,tape-runner,tape-runner");
  all.push_back("tape-runner,tape-runner,black-floss,black-floss");
  return all;
}

INSTANTIATE_TEST_SUITE_P(Kits, LibraryKit, ::testing::ValuesIn(LibraryAndConfigurations()), [](const auto& info) {
  std::string name = info.param;
  for (char& c : name)
    if (!std::isalnum(static_cast<unsigned char>(c))) c = '_';
  return name;
});

TEST(Runner, PlannerPresetsAreNamedAndBadNamesRejected) {
  EXPECT_EQ(PlannerName(planning::PlannerPreset("paper")), "paper");
  EXPECT_EQ(PlannerName(planning::PlannerPreset("full")), "full");
  planning::PlannerOptions p = planning::PlannerPreset("full");
  p.shape_fit = false;
  EXPECT_EQ(PlannerName(p), "custom");
  const planning::PlannerOptions paper = planning::PlannerPreset("paper");
  EXPECT_FALSE(paper.pose_fit || paper.shape_fit || paper.pick_flat_radius > 0) << "the paper's planner has none of this project's steps";
  try {
    planning::PlannerPreset("best");
    ADD_FAILURE();
  } catch (const InputError& e) {
    EXPECT_STREQ(e.what(), "--planner: unknown planner 'best' (known: paper, full)");
  }
  try {
    ScriptedPolicyFactory("greedy");
    ADD_FAILURE();
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("greedy"), std::string::npos);
  }
}

/// `json` without what measures time (keys ending in "seconds", "seconds_mean"), which runs differ in.
Json WithoutTimes(Json json) {
  if (json.is_object()) {
    Json out = Json::object();
    for (auto it = json.begin(); it != json.end(); ++it)
      if (it.key().find("seconds") == std::string::npos) out[it.key()] = WithoutTimes(it.value());
    return out;
  }
  if (json.is_array())
    for (auto& v : json) v = WithoutTimes(v);
  return json;
}

// The same seed gives the same evaluation, step for step (plans, actions, verdicts), with a
// learned policy on a noisy sensor: what a reported figure's reproducibility rests on.
TEST(Runner, TheSameSeedGivesTheSameReportStepForStep) {
  const auto kits = kits::LoadKits("tape-runner");
  const nn::Model model = nn::Model::Load(kModels / "tape-runner");
  const RunOptions o = Protocol(3, 21);
  const auto run = [&] { return RunTrials(kits, Form2FitPolicyFactory(model, planning::PlannerPreset("paper")), o).ToJson(true); };
  const Json a = WithoutTimes(run()), b = WithoutTimes(run());
  ASSERT_FALSE(a.at("per_trial").at(0).at("steps").empty());
  EXPECT_EQ(a, b);
}

TEST(Runner, ObservationsAreWrittenPerTrialAndStepAndTheReportNamesThem) {
  const auto kits = kits::LoadKits("tape-runner");
  perception::testing::TempDir tmp("observations");
  RunOptions o = Protocol(2, 21);
  o.observations = tmp.path() / "observations";
  const TrialReport with = RunTrials(kits, ScriptedPolicyFactory("oracle"), o);
  o.observations.clear();
  const Json without = WithoutTimes(RunTrials(kits, ScriptedPolicyFactory("oracle"), o).ToJson(true));
  const Json j = WithoutTimes(with.ToJson(true));
  for (int t = 0; t < 2; ++t) {
    const Json& steps = j["per_trial"][static_cast<size_t>(t)]["steps"];
    ASSERT_FALSE(steps.empty());
    EXPECT_EQ(j["per_trial"][static_cast<size_t>(t)]["labels"], Json(with.per_trial[static_cast<size_t>(t)].labels));
    for (size_t s = 0; s < steps.size(); ++s) {
      const std::string prefix = fmt::format("observations/trial_{:03d}/step_{:02d}", t, s);
      EXPECT_EQ(steps[s]["heightmap"], prefix);
      const perception::Heightmap hm = perception::ReadHeightmap(tmp.path() / fs::path(prefix).parent_path(), fs::path(prefix).filename());
      EXPECT_EQ(hm.rows(), geometry::Workspace(o.workspace).rows());
    }
  }
  // Writing them changes nothing else.
  Json stripped = j;
  for (Json& t : stripped["per_trial"])
    for (Json& s : t["steps"]) s.erase("heightmap");
  EXPECT_EQ(stripped, without);
}

TEST(TrialReport, FailureModesFollowTheTurnErrorThenThePlaceError) {
  auto step = [](bool success, double theta, double needed, double xy) {
    return Json{{"verdict", {{"success", success}, {"xy_error_mm", xy}}}, {"action", {{"theta_deg", theta}}}, {"needed_turn_deg", needed}};
  };
  EXPECT_EQ(FailureModeOf(step(true, 0, 170, 30)), "ok");
  EXPECT_EQ(FailureModeOf(step(false, 170, -170, 1)), "one_bin") << "wrapped: 20 degrees apart";
  EXPECT_EQ(FailureModeOf(step(false, 0, 151, 1)), "half_turn");
  EXPECT_EQ(FailureModeOf(step(false, 0, 90, 1)), "other_turn");
  EXPECT_EQ(FailureModeOf(step(false, 0, 9, 5)), "place");
  EXPECT_EQ(FailureModeOf(step(false, 0, 9, 4.9)), "seat");
  EXPECT_EQ(FailureModeOf(Json{{"planner_failure", true}}), "unknown");
}

}  // namespace
}  // namespace form2fit::eval
