// A plan made from files equals the plan made in memory: the sensor files (intensity.png,
// depth.png, camera.json) and heightmap PNGs that form2fit writes keep the depth to 0.1 mm, so a
// planner that reads them (`form2fit plan --heightmap`, `form2fit heightmap --frame`) sees the
// world the closed loop sees: the paper's planner plans exactly the same, the default planner
// picks and turns the same and finishes within a cell and a degree. Here, not in perception/,
// because it needs the simulator, a shipped model and the planner; the eval tests link them all.

#include <cmath>
#include <string>

#include <fmt/format.h>
#include <gtest/gtest.h>

#include "form2fit/common/random.h"
#include "form2fit/geometry/transform.h"
#include "form2fit/nn/model.h"
#include "form2fit/perception/heightmap.h"
#include "form2fit/perception/image_io.h"
#include "form2fit/perception/test/test_util.h"
#include "form2fit/planning/planner.h"
#include "form2fit/kits/kit_model.h"
#include "form2fit/sim/scene.h"
#include "form2fit/sim/scene_snapshot.h"
#include "form2fit/sim/sim_camera.h"
#include "form2fit/sim/world.h"

namespace form2fit::eval {
namespace {

namespace fs = std::filesystem;
using perception::Heightmap;
using perception::testing::TempDir;

/// A heightmap PNG rounds each height to the nearest 0.1 mm count: half a count, plus float32
/// rounding of heights up to 0.1 m.
constexpr double kHalfCount = 0.5 * perception::kDepthUnit + 1e-8;
/// The frame path rounds depth (half a count) and then the heightmap it makes (half a count).
constexpr double kTwoHalfCounts = 2 * kHalfCount;
/// Cells of the frame path's heightmap allowed further off, 0.1% of the 360 x 464 grid: rounding a
/// depth by up to 0.05 mm moves its point sideways by up to 0.03 mm (times the tangent of the view
/// angle), so the highest point of a cell on an object's edge can land in the next cell; an edge
/// that lies along a grid line moves a whole run of cells. Measured: 0 to 6 cells in 7 of these
/// scenes, 37 in the 8th (an edge along column 456).
constexpr int kEdgeCells = 167;
/// The default planner's continuous finish (pose fit, shape fit) moves with heights: its hole is
/// the cells within 3 mm of a floor that is a median of heights, and its finest turns are a third
/// of a degree apart. Over these scenes files moved the landing by up to 0.13 cells and theta by
/// up to 0.41 degrees in 15 of the 16 plans, and by 1.23 degrees in one (the frame path's heightmap
/// of scene 4, whose edge cells moved the fit; since the networks' upsampling was made exact, the
/// 2026-12-24 fix; 0.3 degrees before it, 1.1 degrees with heights rounded to whole millimetres, as
/// files were once). Allowed: a cell (2 mm) and 1.5 degrees, a fifth and a tenth of what the success
/// judge allows.
constexpr double kPlaceTolerance = 1.0;  // heightmap cells
constexpr double kThetaTolerance = 1.5 * M_PI / 180;
/// The pick among the 30 best suction pixels, all on the object: with the object patch the whole
/// object votes (the 120 mm object patch takes in all of a tape runner), so picks anywhere on it score within the
/// files' rounding of each other, and files moved the pick (and with it the place) by up to 11
/// cells in these scenes; the action is the same object at the same pose. So the check is where
/// the object lands: the centroid of the plan's landing footprint, and the footprint's size (the
/// same object). Measured over these scenes: the centroids within 0.8 cells of each other for the
/// paper's planner, 0.4 for the default one (whose finish is allowed kPlaceTolerance), and the
/// footprints' sizes within 3%.
constexpr double kLandingTolerance = 2.0;  // heightmap cells (4 mm, one network pixel)
constexpr double kFootprintFraction = 0.1;  // the footprints' sizes, relative
/// The sub-bin turn is continuous in the descriptor distances: files moved it by under 0.1 degrees
/// in 15 of these 16 plans and by 2.5 degrees in one (a flat parabola through the neighbouring
/// bins). Allowed: 3 degrees, a fifth of what the success judge allows.
constexpr double kSubBinTolerance = 3.0 * M_PI / 180;
/// Scenes to plan on.
constexpr uint64_t kScenes = 8;

/// One scene (loose objects as in `eval success`: random kit pose, objects anywhere in the object
/// half) written by WriteSceneSnapshot, as `scene render` writes it, and read back two ways.
struct SceneFiles {
  Heightmap in_memory;   ///< ComputeHeightmap on the captured frame, never written.
  Heightmap written;     ///< heightmap_{gray,depth}.png: what `form2fit plan --heightmap` reads.
  Heightmap from_frame;  ///< `form2fit heightmap --frame`: the frame's files to a heightmap, before writing.
  Heightmap from_frame_files;  ///< the same, written and read back, as the planner reads it.
};

SceneFiles RenderAndReadBack(uint64_t seed) {
  const std::vector<kits::KitModel> kits = kits::LoadKits("tape-runner");
  const geometry::Workspace ws;
  TempDir tmp("plan_from_files");
  Rng rng = MakeRng(seed, 0);
  sim::World world(sim::SampleScene(kits, ws, sim::SceneOptions{}, rng));
  world.Settle();
  sim::SimCamera camera(world, sim::SimCameraOptions{}, seed);
  SceneFiles out;
  out.in_memory = sim::WriteSceneSnapshot(world, camera, tmp.path());
  out.written = perception::ReadHeightmap(tmp.path(), "heightmap");
  // What apps/heightmap_command.cc does with its default --fill-radius.
  out.from_frame = perception::ComputeHeightmap(perception::ReadRgbdFrame(tmp.path()), ws);
  perception::WriteHeightmap(tmp.path() / "hm", "heightmap", out.from_frame);
  out.from_frame_files = perception::ReadHeightmap(tmp.path() / "hm", "heightmap");
  return out;
}

/// The scenes, rendered once for all tests here.
const std::vector<SceneFiles>& Scenes() {
  static const std::vector<SceneFiles> scenes = [] {
    std::vector<SceneFiles> s;
    for (uint64_t seed = 0; seed < kScenes; ++seed) s.push_back(RenderAndReadBack(seed));
    return s;
  }();
  return scenes;
}

const nn::Model& TapeRunnerModel() {
  static const nn::Model model = nn::Model::Load(fs::path(FORM2FIT_SOURCE_DIR) / "models" / "tape-runner");
  return model;
}

/// Where a plan puts the object: the mean of its landing footprint (heightmap cells).
Eigen::Vector2d LandingCentroid(const planning::Plan& plan) {
  Eigen::Vector2d sum = Eigen::Vector2d::Zero();
  for (const auto& rc : plan.landing_rc) sum += rc;
  return plan.landing_rc.empty() ? sum : Eigen::Vector2d(sum / double(plan.landing_rc.size()));
}

/// The same object at the same pose: the landing footprints agree in place and size.
void ExpectSameLanding(const planning::Plan& a, const planning::Plan& b, double tolerance) {
  ASSERT_FALSE(a.landing_rc.empty());
  const double off = (LandingCentroid(a) - LandingCentroid(b)).norm();
  EXPECT_LE(off, tolerance);
  EXPECT_NEAR(double(b.landing_rc.size()), double(a.landing_rc.size()), kFootprintFraction * a.landing_rc.size()) << "the same object";
}

/// Cells where |a - b| > tolerance.
int CellsOff(const Heightmap& a, const Heightmap& b, double tolerance) {
  cv::Mat difference;
  cv::absdiff(a.height, b.height, difference);
  return cv::countNonZero(difference > tolerance);
}

TEST(PlanFromFiles, HeightmapsFromWrittenFilesEqualTheOneInMemoryWithinTheRounding) {
  for (uint64_t seed = 0; seed < kScenes; ++seed) {
    SCOPED_TRACE(fmt::format("scene seed {}", seed));
    const SceneFiles& s = Scenes()[seed];
    EXPECT_EQ(CellsOff(s.written, s.in_memory, kHalfCount), 0);
    EXPECT_EQ(cv::countNonZero(s.written.gray != s.in_memory.gray), 0);
    const int edge_cells = CellsOff(s.from_frame, s.in_memory, kHalfCount);
    EXPECT_LE(edge_cells, kEdgeCells);
    EXPECT_LE(CellsOff(s.from_frame_files, s.in_memory, kTwoHalfCounts), kEdgeCells);
  }
}

// The paper's planner (the best pick-place pair, no pose or shape fit) makes discrete choices on the
// network maps: files 0.05 mm off give its rotation exactly, the object landing within one network
// pixel and its sub-bin turn within kSubBinTolerance.
TEST(PlanFromFiles, ThePaperPlannerPlansTheSameFromWrittenFiles) {
  const geometry::Workspace ws;
  planning::PlannerOptions paper;
  paper.pose_fit = paper.shape_fit = false;
  for (uint64_t seed = 0; seed < kScenes; ++seed) {
    SCOPED_TRACE(fmt::format("scene seed {}", seed));
    const SceneFiles& s = Scenes()[seed];
    const planning::Plan plan = planning::PlanStep(TapeRunnerModel(), s.in_memory, ws, paper);
    ASSERT_TRUE(plan.valid);
    for (const Heightmap* files : {&s.written, &s.from_frame_files}) {
      const planning::Plan from_files = planning::PlanStep(TapeRunnerModel(), *files, ws, paper);
      ASSERT_TRUE(from_files.valid);
      ExpectSameLanding(plan, from_files, kLandingTolerance);
      EXPECT_EQ(from_files.rotation, plan.rotation);
      EXPECT_LE(std::abs(from_files.theta - plan.theta), kSubBinTolerance);
    }
  }
}

// The default planner takes the same object and the same rotation from files; its continuous
// finish lands the object within a cell and a degree.
TEST(PlanFromFiles, TheDefaultPlannerPicksAndTurnsTheSameFromWrittenFiles) {
  const geometry::Workspace ws;
  for (uint64_t seed = 0; seed < kScenes; ++seed) {
    SCOPED_TRACE(fmt::format("scene seed {}", seed));
    const SceneFiles& s = Scenes()[seed];
    const planning::Plan plan = planning::PlanStep(TapeRunnerModel(), s.in_memory, ws);
    ASSERT_TRUE(plan.valid);
    for (const Heightmap* files : {&s.written, &s.from_frame_files}) {
      const planning::Plan from_files = planning::PlanStep(TapeRunnerModel(), *files, ws);
      ASSERT_TRUE(from_files.valid);
      ExpectSameLanding(plan, from_files, kPlaceTolerance);
      EXPECT_EQ(from_files.rotation, plan.rotation);
      EXPECT_LE(std::abs(from_files.theta - plan.theta), kThetaTolerance);
    }
  }
}

// The pose fit's gate (PlannerOptions::pose_fit_max_turn): a fit that turns the object further from
// the pair's turn than the limit is refused, and the plan is the one without a pose fit; within
// the limit it is the ungated plan.
TEST(PlanFromFiles, APoseFitTurningFurtherThanTheLimitIsRefused) {
  const geometry::Workspace ws;
  planning::PlannerOptions ungated = planning::PlannerPreset("full");
  ungated.shape_fit = false;  // what the pose fit decided, unfinished
  planning::PlannerOptions no_fit = ungated;
  no_fit.pose_fit = false;
  int fitted = 0;
  for (uint64_t seed = 0; seed < kScenes; ++seed) {
    SCOPED_TRACE(fmt::format("scene seed {}", seed));
    const Heightmap& hm = Scenes()[seed].in_memory;
    const planning::NetworkOutputs net = planning::RunNetworks(TapeRunnerModel(), hm, ws);
    const planning::Plan unlimited = planning::PlanStep(TapeRunnerModel(), hm, ws, ungated, net);
    const planning::Plan none = planning::PlanStep(TapeRunnerModel(), hm, ws, no_fit, net);
    ASSERT_TRUE(unlimited.valid && none.valid);
    if (!unlimited.pose_fitted) continue;
    ++fitted;
    const double change = unlimited.pose_fit_turn_change;
    ASSERT_TRUE(std::isfinite(change));
    EXPECT_NEAR(change, std::abs(geometry::WrapAngle(unlimited.theta - none.theta)), 1e-9);
    if (change < 1e-6) continue;  // the fit kept the turn: no limit refuses it
    planning::PlannerOptions gated = ungated;
    gated.pose_fit_max_turn = change * 0.99;
    const planning::Plan refused = planning::PlanStep(TapeRunnerModel(), hm, ws, gated, net);
    EXPECT_FALSE(refused.pose_fitted);
    EXPECT_EQ(refused.theta, none.theta);
    EXPECT_EQ(refused.place_rc, none.place_rc);
    gated.pose_fit_max_turn = std::min(M_PI, change * 1.01 + 1e-9);
    const planning::Plan taken = planning::PlanStep(TapeRunnerModel(), hm, ws, gated, net);
    EXPECT_TRUE(taken.pose_fitted);
    EXPECT_EQ(taken.theta, unlimited.theta);
    EXPECT_EQ(taken.place_rc, unlimited.place_rc);
  }
  EXPECT_GE(fitted, kScenes / 2) << "the pose fit should fit most of these scenes";
}

TEST(PlanFromFiles, NetworkOutputsComputedOnceGiveThePlanAndTheTopPairsRankTheSearch) {
  const geometry::Workspace ws;
  const nn::Model model = nn::Model::Load(std::filesystem::path(FORM2FIT_SOURCE_DIR) / "models" / "fruits");
  const std::vector<kits::KitModel> kits = kits::LoadKits("fruits", ws);
  Rng rng = MakeRng(17);
  sim::World world(sim::SampleScene(kits, ws, {}, rng));
  world.Settle();
  sim::SimCamera camera(world, {}, 17);
  const Heightmap hm = perception::ComputeHeightmap(camera.Capture(), ws);
  const planning::NetworkOutputs net = planning::RunNetworks(model, hm, ws);
  for (const std::string name : {"paper", "full"}) {
    const planning::PlannerOptions o = planning::PlannerPreset(name);
    const planning::Plan a = planning::PlanStep(model, hm, ws, o), b = planning::PlanStep(model, hm, ws, o, net);
    ASSERT_TRUE(a.valid) << name;
    EXPECT_EQ(a.ToJson(), b.ToJson()) << name;
    ASSERT_FALSE(a.top_pairs.empty());
    EXPECT_LE(a.top_pairs.size(), static_cast<size_t>(planning::kTopPairs));
    EXPECT_FLOAT_EQ(static_cast<float>(a.top_pairs[0].distance), static_cast<float>(a.distance)) << name;
    for (size_t i = 1; i < a.top_pairs.size(); ++i) {
      EXPECT_LE(a.top_pairs[i - 1].distance, a.top_pairs[i].distance);
      EXPECT_NE(a.top_pairs[i].pick_rc, a.top_pairs[0].pick_rc) << "one pair per pick";
    }
  }
}

}  // namespace
}  // namespace form2fit::eval
