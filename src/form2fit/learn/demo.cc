#include "form2fit/learn/demo.h"

#include <algorithm>

#include <fmt/format.h>

#include "form2fit/common/data_dir.h"
#include "form2fit/common/error.h"
#include "form2fit/common/random.h"
#include "form2fit/nn/model.h"
#include "form2fit/nn/options.h"
#include "form2fit/perception/sensor_profile.h"
#include "form2fit/planning/planner.h"
#include "form2fit/sim/scene.h"
#include "form2fit/sim/scene_snapshot.h"
#include "form2fit/sim/world.h"

namespace form2fit::learn {

namespace fs = std::filesystem;

DemoSetup PlanDemo(const kits::KitModel& kit, const DemoOptions& o) {
  DemoSetup s;
  std::error_code ec;
  const fs::path shipped = DataDir() / "models" / kit.name;
  s.fine_tune = !o.from_scratch && fs::exists(shipped / "model.json", ec);
  if (s.fine_tune) {
    s.shipped = shipped;
    const geometry::WorkspaceConfig grid = nn::ReadModelInfo(shipped).workspace;
    if (o.workspace && !geometry::SameGrid(*o.workspace, grid))
      throw InputError(fmt::format("--pixel-size-mm: {} was trained on {}; use --from-scratch for another grid", shipped.string(),
                                   geometry::DescribeGrid(grid)));
    s.workspace = grid;
  } else {
    s.workspace = o.workspace.value_or(geometry::WorkspaceConfig{});
  }
  s.camera.sensor = perception::LoadSensorProfile(o.sensor);
  s.scene = o.out / "scene";
  s.data = o.out / "data";
  s.model = o.out / "model";
  s.pictures = o.out / "assembly";

  collect::CollectorOptions& c = s.collection;
  c.sequences = o.sequences > 0 ? o.sequences : s.fine_tune ? kFineTuneSequences : kScratchSequences;
  c.seed = o.seed;
  c.workers = 2;
  c.camera = s.camera;
  c.workspace = s.workspace;

  nn::TrainConfig& t = s.training;
  t.data = {s.data};
  t.out = s.model;
  t.network = nn::ProfileNetworkOptions("cpu");
  t.train = nn::ProfileTrainOptions("cpu");
  t.train.seed = o.seed + 1;
  if (s.fine_tune) {
    t.init = shipped;
    t.train.steps = kFineTuneSteps;
    t.train.learning_rate = kFineTuneLearningRate;
  }
  if (o.steps > 0) t.train.steps = o.steps;

  eval::RunOptions& r = s.trials;
  r.trials = o.trials;
  r.trials_per_kit_pose = std::max(1, o.trials / 4);
  r.seed = o.seed + 2;
  r.camera = s.camera;
  r.workspace = s.workspace;
  return s;
}

DemoResult RunDemo(const kits::KitModel& kit, const DemoSetup& s, const DemoProgress& progress) {
  std::error_code ec;
  for (const auto& d : {s.data, s.model, s.pictures}) fs::remove_all(d, ec);  // the demo's own folders: a rerun starts over
  const geometry::Workspace ws(s.workspace);
  auto start = [&](const std::string& stage, int total) {
    if (progress.start) progress.start(stage, total);
  };
  auto update = [&](int done, double rate) {
    if (progress.update) progress.update(done, rate);
  };
  auto finish = [&] {
    if (progress.finish) progress.finish();
  };
  {
    Rng rng = MakeRng(s.collection.seed);
    sim::World world(sim::SampleScene({kit}, ws, sim::SceneOptions{}, rng));
    world.Settle();
    sim::SimCamera camera(world, s.camera, s.collection.seed);
    sim::WriteSceneSnapshot(world, camera, s.scene);
  }
  DemoResult out;
  start("collect", s.collection.sequences);
  out.collection = collect::Collect(kit, s.data, s.collection, [&](int done, int, const collect::CollectionStats&) { update(done, 0); });
  finish();
  if (progress.collected) progress.collected(out.collection);
  start("train", 0);
  out.training = nn::Train(s.training);
  finish();
  const nn::Model model = nn::Model::Load(s.model);
  auto trials = [&](const std::string& stage, const eval::PolicyFactory& policy) {
    start(stage, s.trials.trials);
    eval::TrialReport r = eval::RunTrials({kit}, policy, s.trials, [&](int done, int, double rate) { update(done, rate); });
    finish();
    return r;
  };
  out.full = trials("trials full", eval::Form2FitPolicyFactory(model, planning::PlannerPreset("full"), s.pictures));
  out.paper = trials("trials paper", eval::Form2FitPolicyFactory(model, planning::PlannerPreset("paper")));
  out.oracle = eval::RunTrials({kit}, eval::ScriptedPolicyFactory("oracle"), s.trials);
  out.random = eval::RunTrials({kit}, eval::ScriptedPolicyFactory("random"), s.trials);
  return out;
}

}  // namespace form2fit::learn
