#include "form2fit/inspect/inspector.h"

#include <cmath>
#include <fstream>
#include <limits>

#include <fmt/format.h>
#include <gtest/gtest.h>

#include "form2fit/common/error.h"
#include "form2fit/common/json.h"
#include "form2fit/eval/cell.h"
#include "form2fit/kits/kit_model.h"
#include "form2fit/nn/model.h"
#include "form2fit/nn/options.h"
#include "form2fit/perception/heightmap.h"
#include "form2fit/perception/test/test_util.h"
#include "form2fit/planning/planner.h"

namespace form2fit::inspect {
namespace {

namespace fs = std::filesystem;
using perception::testing::Contains;
using perception::testing::TempDir;

/// A fruits scene of the simulated cell written as `plan --heightmap` reads it, and the shipped
/// fruits model.
class InspectorTest : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    dir_ = new TempDir("inspector");
    model_ = new nn::Model(nn::Model::Load("fruits"));
    eval::RunOptions o;
    o.seed = 3;
    o.workspace = model_->info().workspace;
    eval::Cell cell(kits::LoadKits("fruits", geometry::Workspace(o.workspace)), o);
    perception::WriteHeightmap(dir_->path() / "scene", "heightmap", cell.Observe().heightmap);
    heightmap_ = new perception::Heightmap(perception::ReadHeightmap(dir_->path() / "scene", "heightmap"));
  }
  static void TearDownTestSuite() {
    delete heightmap_;
    delete model_;
    delete dir_;
  }
  static Sources WithModel() {
    Sources s;
    s.model = "fruits";
    s.heightmap = dir_->path() / "scene";
    return s;
  }
  static Json Get(Inspector& inspector, const std::string& route, const Params& params, int status = 200) {
    const Reply r = inspector.Api(route, params);
    EXPECT_EQ(r.status, status) << route << ": " << r.body;
    EXPECT_EQ(r.content_type, "application/json");
    return Json::parse(r.body);
  }
  static TempDir* dir_;
  static nn::Model* model_;
  static perception::Heightmap* heightmap_;
};
TempDir* InspectorTest::dir_ = nullptr;
nn::Model* InspectorTest::model_ = nullptr;
perception::Heightmap* InspectorTest::heightmap_ = nullptr;

TEST_F(InspectorTest, ThePlanViewShowsWhatThePlannerPlansOnTheSameFiles) {
  Inspector inspector(WithModel());
  const geometry::Workspace ws(model_->info().workspace);
  for (const std::string planner : {"paper", "full"}) {
    const Json shown = Get(inspector, "plan", {{"scene", "heightmap"}, {"planner", planner}});
    const planning::Plan plan = planning::PlanStep(*model_, *heightmap_, ws, planning::PlannerPreset(planner));
    ASSERT_TRUE(plan.valid);
    EXPECT_EQ(shown["p_rc"], plan.ToJson()["p_rc"]) << planner;
    EXPECT_EQ(shown["q_rc"], plan.ToJson()["q_rc"]) << planner;
    EXPECT_DOUBLE_EQ(shown["theta_rad"].get<double>(), plan.theta) << planner;
    EXPECT_EQ(shown["top_pairs"].size(), plan.top_pairs.size());
    EXPECT_LE(shown["picks"].size(), 10u);
  }
  const Reply map = inspector.Api("map.png", {{"scene", "heightmap"}, {"map", "suction"}});
  EXPECT_EQ(map.status, 200);
  EXPECT_EQ(map.content_type, "image/png");
  EXPECT_EQ(map.body.substr(1, 3), "PNG");
}

TEST_F(InspectorTest, ACorrespondenceIsTheNearestKitDescriptorOverEveryTurnAndTheSearchWithThatPick) {
  Inspector inspector(WithModel());
  const geometry::Workspace ws(model_->info().workspace);
  const planning::Plan plan = planning::PlanStep(*model_, *heightmap_, ws, planning::PlannerPreset("paper"));
  ASSERT_TRUE(plan.valid);
  const Eigen::Vector2d click = plan.pick_rc + Eigen::Vector2d(0.3, -0.4);  // inside the pick's network pixel
  const Json c = Get(inspector, "correspond", {{"scene", "heightmap"}, {"row", fmt::format("{}", click.x())}, {"col", fmt::format("{}", click.y())}});
  EXPECT_EQ(c["pick_rc"], Json({plan.pick_rc.x(), plan.pick_rc.y()}));

  // Brute force, from the descriptors themselves: every kit-half network pixel, every turn.
  const int ds = model_->info().network.downsample, R = model_->info().network.rotations;
  const nn::DescriptorMap object = model_->ObjectDescriptors(perception::ObjectHalf(*heightmap_, ws));
  const nn::KitDescriptorSet kit = model_->KitDescriptors(perception::KitHalf(*heightmap_, ws));
  const int pr = static_cast<int>(plan.pick_rc.x()) / ds, pc = (static_cast<int>(plan.pick_rc.y()) - ws.half_cols()) / ds;
  double best = std::numeric_limits<double>::infinity();
  int best_k = -1;
  Eigen::Vector2d best_q = Eigen::Vector2d::Zero();
  for (int k = 0; k < R; ++k) {
    const nn::DescriptorMap& rot = kit.rotations[static_cast<size_t>(k)];
    for (int r = 0; r < ws.rows() / ds; ++r)
      for (int col = 0; col < ws.half_cols() / ds; ++col) {
        const Eigen::Vector2d u = nn::RotatePoint(kit.window.ToWindow(Eigen::Vector2d(r + 0.5, col + 0.5)), nn::RotationAngle(k, R), rot.rows, rot.cols);
        const int ur = static_cast<int>(std::floor(u.x())), uc = static_cast<int>(std::floor(u.y()));
        if (ur < 0 || ur >= rot.rows || uc < 0 || uc >= rot.cols) continue;
        double d2 = 0;
        for (int i = 0; i < object.dim; ++i) d2 += std::pow(object.at(pr, pc)[i] - rot.at(ur, uc)[i], 2);
        if (std::sqrt(d2) < best) {
          best = std::sqrt(d2);
          best_k = k;
          best_q = Eigen::Vector2d(r * ds + ds / 2.0, col * ds + ds / 2.0);
        }
      }
  }
  EXPECT_EQ(c["best"]["rotation_index"].get<int>(), best_k);
  EXPECT_EQ(c["best"]["q_rc"], Json({best_q.x(), best_q.y()}));
  EXPECT_NEAR(c["best"]["distance"].get<double>(), best, 1e-4);
  EXPECT_EQ(c["rotations"].size(), static_cast<size_t>(R));
  // With that pick alone the paper's planner makes its own plan: the pick was its best (up to the
  // float rounding of the search's matrix products, whose shapes differ).
  EXPECT_TRUE(c["planner_match"]["valid"].get<bool>());
  EXPECT_NEAR(c["planner_match"]["q_rc"][0].get<double>(), plan.place_rc.x(), 0.05);
  EXPECT_NEAR(c["planner_match"]["q_rc"][1].get<double>(), plan.place_rc.y(), 0.05);
  EXPECT_EQ(c["planner_match"]["rotation_index"].get<int>(), plan.rotation);
  const Reply strip = inspector.Api("correspond.png", {{"scene", "heightmap"}, {"row", "150"}, {"col", "350"}});
  EXPECT_EQ(strip.status, 200);
  EXPECT_EQ(strip.content_type, "image/png");
}

TEST_F(InspectorTest, BadRequestsGetAClearMessageAndTheInspectorGoesOn) {
  Inspector inspector(WithModel());
  struct Case {
    std::string route;
    Params params;
    int status;
    std::string says;
  };
  const std::vector<Case> cases = {
      {"plan", {}, 400, "missing parameter 'scene'"},
      {"plan", {{"scene", "bogus"}}, 400, "scene 'bogus': expected heightmap"},
      {"plan", {{"scene", "heightmap"}, {"planner", "fast"}}, 400, "planner: 'fast' (known: paper, full)"},
      {"plan", {{"scene", "sim:3"}}, 404, "no simulated cell"},
      {"plan", {{"scene", "data:0:0"}}, 404, "no dataset"},
      {"plan", {{"scene", "eval:0:0"}}, 404, "no evaluation"},
      {"correspond", {{"scene", "heightmap"}, {"row", "10"}, {"col", "20"}}, 400, "is on the kit half"},
      {"correspond", {{"scene", "heightmap"}, {"row", "-1"}, {"col", "300"}}, 400, "row: -1 is outside"},
      {"correspond", {{"scene", "heightmap"}, {"row", "nan"}, {"col", "300"}}, 400, "row: 'nan' is not a number"},
      {"correspond", {{"scene", "heightmap"}, {"row", "1e3"}, {"col", "300"}}, 400, "row: 1000 is outside"},
      {"dataset/step", {{"seq", "-2"}, {"step", "0"}}, 400, "seq: '-2' is not a whole number"},
      {"heightmap.png", {{"scene", "heightmap"}, {"channel", "ir"}}, 400, "channel: 'ir'"},
      {"nothing", {}, 404, "no API route '/api/nothing'"},
  };
  for (const Case& c : cases) {
    const Json j = Get(inspector, c.route, c.params, c.status);
    EXPECT_TRUE(Contains(j.value("error", ""), c.says)) << c.route;
  }
  EXPECT_EQ(inspector.Api("status", {}).status, 200);

  Sources no_model;
  no_model.heightmap = dir_->path() / "scene";
  Inspector without(no_model);
  EXPECT_TRUE(Contains(Get(without, "plan", {{"scene", "heightmap"}}, 404)["error"], "no model: start form2fit inspect with --model"));
  EXPECT_EQ(without.Api("heightmap.png", {{"scene", "heightmap"}, {"channel", "depth"}}).status, 200);
  Sources absent;
  absent.data = dir_->path() / "absent";
  EXPECT_THROW(Inspector{absent}, InputError);
}

TEST_F(InspectorTest, AnEvaluationFolderIsIndexedByFailureModeAndItsStepsOpenAsScenes) {
  const fs::path ev = dir_->path() / "eval";
  perception::WriteHeightmap(ev / "observations" / "trial_000", "step_00", *heightmap_);
  const Json verdict_ok = {{"success", true}, {"xy_error_mm", 0.5}};
  const Json verdict_far = {{"success", false}, {"xy_error_mm", 9.0}};
  const Json report = {
      {"kit", "fruits"}, {"success_rate", 0.5}, {"sensor", "structured-light"},
      {"per_trial",
       {{{"trial", 0},
         {"labels", {"fruits/apple", "fruits/lemon"}},
         {"placed", {1, 0}},
         {"steps",
          {{{"object", 0}, {"sealed", true}, {"first_placement", true}, {"success", true}, {"verdict", verdict_ok},
            {"action", {{"theta_deg", 10.0}}}, {"needed_turn_deg", 12.0}, {"heightmap", "observations/trial_000/step_00"}},
           {{"object", 1}, {"sealed", true}, {"first_placement", true}, {"verdict", verdict_far},
            {"action", {{"theta_deg", 10.0}}}, {"needed_turn_deg", -170.0}, {"heightmap", "../scene/heightmap"}},
           {{"object", -1}, {"sealed", false}, {"action", {{"theta_deg", 0.0}}}}}}}}}};
  WriteJsonFile(ev / "success.json", report);
  Sources s = WithModel();
  s.eval = ev;
  Inspector inspector(s);
  const Json index = Get(inspector, "eval", {});
  EXPECT_EQ(index["failure_modes"], Json({{"ok", 1}, {"half_turn", 1}}));
  EXPECT_EQ(index["not_sealed"].get<int>(), 1);
  ASSERT_EQ(index["trials"][0]["steps"].size(), 3u);
  EXPECT_EQ(index["trials"][0]["steps"][1]["label"], "fruits/lemon");
  const Json step = Get(inspector, "eval/step", {{"trial", "0"}, {"step", "0"}});
  EXPECT_EQ(step["scene"], "eval:0:0");
  EXPECT_EQ(Get(inspector, "plan", {{"scene", "eval:0:0"}, {"planner", "paper"}})["p_rc"],
            Get(inspector, "plan", {{"scene", "heightmap"}, {"planner", "paper"}})["p_rc"]) << "the same heightmap";
  // A report that names a heightmap outside its folder is refused, not read.
  EXPECT_TRUE(Contains(Get(inspector, "plan", {{"scene", "eval:0:1"}}, 404)["error"], "'..'"));
  EXPECT_TRUE(Contains(Get(inspector, "eval/step", {{"trial", "0"}, {"step", "7"}}, 404)["error"], "the trial has 3 steps"));

  // A corrupt report: a message naming it, and the rest still answers.
  const fs::path bad = dir_->path() / "bad_eval";
  fs::create_directories(bad);
  std::ofstream(bad / "success.json") << "{\"per_trial\": [";
  s.eval = bad;
  Inspector broken(s);
  EXPECT_TRUE(Contains(Get(broken, "eval", {}, 400)["error"], "success.json"));
  EXPECT_EQ(broken.Api("plan", {{"scene", "heightmap"}}).status, 200);
}

}  // namespace
}  // namespace form2fit::inspect
