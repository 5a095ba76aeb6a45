#include <chrono>
#include <memory>

#include <fmt/format.h>

#include "form2fit/apps/commands.h"
#include "form2fit/apps/planner_flags.h"
#include "form2fit/apps/workspace_flags.h"
#include "form2fit/perception/sensor_profile.h"
#include "form2fit/collect/collector.h"
#include "form2fit/common/data_dir.h"
#include "form2fit/common/error.h"
#include "form2fit/common/progress.h"
#include "form2fit/eval/runner.h"
#include "form2fit/eval/paper_figures.h"
#include "form2fit/nn/model.h"
#include "form2fit/nn/trainer.h"
#include "form2fit/sim/scene_snapshot.h"

namespace form2fit::apps {
namespace {

namespace fs = std::filesystem;

struct DemoFlags {
  std::string out = "out/demo";
  std::string kit = "fruits";
  int trials = 8;
  int sequences = 0;  // 0: 30 fine-tuning, 100 from scratch
  int steps = 0;      // 0: 100 fine-tuning, the profile's from scratch
  uint64_t seed = 0;
  bool from_scratch = false;
  std::string sensor = "structured-light";
  WorkspaceFlags workspace;
};

double Since(std::chrono::steady_clock::time_point t) { return std::chrono::duration<double>(std::chrono::steady_clock::now() - t).count(); }

// The whole idea on one kit: collect disassembly data by trial and error, learn from it (fine-tune
// the shipped model, or from nothing), and assemble the kit at random poses with what was learned.
void DemoCommand(const DemoFlags& f) {
  const auto t0 = std::chrono::steady_clock::now();
  const fs::path out = f.out, data = out / "data", model_dir = out / "model", pictures = out / "assembly";
  std::error_code ec;
  for (const auto& d : {data, model_dir, pictures}) fs::remove_all(d, ec);  // the demo's own folders: a rerun starts over
  const auto kits = kits::LoadKits(f.kit, geometry::Workspace(f.workspace.Config()));
  if (kits.size() != 1) throw InputError(fmt::format("--kit '{}': the demo runs on one kit", f.kit));
  const fs::path shipped = DataDir() / "models" / kits[0].name;
  const bool fine_tune = !f.from_scratch && fs::exists(shipped / "model.json", ec);
  // Fine-tuning keeps the shipped model's grid; from scratch the flag's.
  const geometry::Workspace ws(fine_tune ? f.workspace.ForModel(nn::ReadModelInfo(shipped), shipped.string()) : f.workspace.Config());
  const int sequences = f.sequences > 0 ? f.sequences : fine_tune ? 30 : 100;
  sim::SimCameraOptions camera_options;
  camera_options.sensor = perception::LoadSensorProfile(f.sensor);
  fmt::print("form2fit demo on the simulated cell: kit {}, seed {}, sensor {}\n\n", kits[0].name, f.seed, camera_options.sensor.name);
  {
    Rng rng = MakeRng(f.seed);
    sim::World world(sim::SampleScene(kits, ws, sim::SceneOptions{}, rng));
    world.Settle();
    sim::SimCamera camera(world, camera_options, f.seed);
    sim::WriteSceneSnapshot(world, camera, out / "scene");
  }

  // 1. Disassembly by trial and error, labels by time reversal.
  fmt::print("1. collect: {} disassembly sequences with the kit affixed (exploration, no labels)\n", sequences);
  collect::CollectorOptions copt;
  copt.sequences = sequences;
  copt.seed = f.seed;
  copt.workers = 2;
  copt.camera = camera_options;
  copt.workspace = ws.config();
  Progress cbar("sequences", sequences);
  const collect::CollectionStats cs = collect::Collect(kits[0], data, copt, [&](int done, int, const collect::CollectionStats&) { cbar.Update(done); });
  cbar.Finish();
  fmt::print("   {} steps, suction sealed {} of {} attempts, kit reset by rewinding in {} of {} sequences ({:.0f} s)\n\n", cs.steps,
             cs.suction_successes, cs.suction_attempts, cs.resets_by_rewind, cs.sequences, cs.seconds);

  // 2. Training.
  nn::TrainConfig tcfg;
  tcfg.data = {data};
  tcfg.out = model_dir;
  tcfg.network = nn::ProfileNetworkOptions("cpu");
  tcfg.train = nn::ProfileTrainOptions("cpu");
  tcfg.train.seed = f.seed + 1;
  if (fine_tune) {
    tcfg.init = shipped;
    tcfg.train.steps = 100;
    tcfg.train.learning_rate = 3e-4;
  }
  if (f.steps > 0) tcfg.train.steps = f.steps;
  fmt::print("2. train: {} ({} steps per network, cpu profile)\n", fine_tune ? "fine-tune the shipped model " + shipped.string() : "from scratch",
             tcfg.train.steps);
  const Json model_json = nn::Train(tcfg);
  fmt::print("\n");

  // 3. Assembly at random kit and object poses, every policy through the same loop and judge.
  fmt::print("3. assemble: {} trials, kit yaw within +-120 deg, objects within +-180 deg (kit fixed during collection)\n", f.trials);
  const nn::Model model = nn::Model::Load(model_dir);
  eval::RunOptions eopt;
  eopt.trials = f.trials;
  eopt.trials_per_kit_pose = std::max(1, f.trials / 4);
  eopt.seed = f.seed + 2;
  eopt.camera = camera_options;
  eopt.workspace = ws.config();
  Progress ebar("trials (full planner)", f.trials);
  const eval::TrialReport full = eval::RunTrials(kits, eval::Form2FitPolicyFactory(model, planning::PlannerPreset("full"), pictures), eopt,
                                                 [&](int d, int, double rate) { ebar.Update(d, fmt::format("success {:.2f}", rate)); });
  ebar.Finish();
  Progress pbar("trials (paper's planner)", f.trials);
  const eval::TrialReport paper_planner = eval::RunTrials(kits, eval::Form2FitPolicyFactory(model, planning::PlannerPreset("paper")), eopt,
                                                          [&](int d, int, double rate) { pbar.Update(d, fmt::format("success {:.2f}", rate)); });
  pbar.Finish();
  const eval::TrialReport oracle = eval::RunTrials(kits, eval::ScriptedPolicyFactory("oracle"), eopt);
  const eval::TrialReport random = eval::RunTrials(kits, eval::ScriptedPolicyFactory("random"), eopt);

  const auto paper = eval::PaperSuccess(kits[0].name, false);
  auto cell = [](const eval::TrialReport& r) {
    const Interval ci = r.ci95();
    return fmt::format("{:.2f} [{:.2f}, {:.2f}]", r.success_rate(), ci.lo, ci.hi);
  };
  fmt::print("\n| {} ({} trials, sensor {}) | Form2Fit, full planner | Form2Fit, paper's planner | paper (real robot) |\n|---|---|---|---|\n",
             kits[0].name, f.trials, camera_options.sensor.name);
  const auto per_full = full.per_object(), per_paper = paper_planner.per_object();
  for (size_t i = 0; i < per_full.size(); ++i)
    fmt::print("| {} | {:.2f} | {:.2f} | |\n", std::get<0>(per_full[i]), double(std::get<1>(per_full[i])) / std::get<2>(per_full[i]),
               double(std::get<1>(per_paper[i])) / std::get<2>(per_paper[i]));
  fmt::print("| **mean** | **{}** | **{}** | {} |\n", cell(full), cell(paper_planner), paper ? fmt::format("{:.2f}", *paper) : "-");
  fmt::print("| oracle (ground truth), same trials and judge | {} | | |\n| random | {} | | |\n\n", cell(oracle), cell(random));
  fmt::print("Success: each object's first placement (95% Wilson intervals over {} placements). Development seed {}: for reported\n"
             "figures use eval success on held-out seeds (>= 1000), docs/RESULTS.md.\n\n",
             full.placements(), eopt.seed);
  fmt::print("pictures:\n  {}/scene/preview.png            the cell's heightmap (gray above, height below)\n", f.out);
  fmt::print("  {}/assembly/step_NN_plan.png    chosen pick (circle), place (cross) and turn on the heightmap\n", f.out);
  fmt::print("  {}/assembly/step_NN_maps.png    place (kit half) and suction (object half) probabilities\n", f.out);
  fmt::print("data: {}; model: {} (train_log.csv); {:.0f} s in all\n", data.string(), model_dir.string(), Since(t0));
}

}  // namespace

void AddDemoCommand(CLI::App& app) {
  auto f = std::make_shared<DemoFlags>();
  CLI::App* demo = app.add_subcommand("demo", "The whole idea on the simulated cell: collect by disassembly, learn, assemble");
  demo->add_option("--out", f->out, "Folder for data, model and pictures")->capture_default_str();
  demo->add_option("--kit", f->kit, "Training kit")->capture_default_str();
  demo->add_option("--trials", f->trials, "Assembly trials")->capture_default_str();
  demo->add_option("--sequences", f->sequences, "Disassembly sequences (default 30 to fine-tune, 100 from scratch)");
  demo->add_option("--steps", f->steps, "Training steps per network (default 100 to fine-tune, the cpu profile's from scratch)");
  demo->add_option("--seed", f->seed, "Random seed")->capture_default_str();
  demo->add_flag("--from-scratch", f->from_scratch, "Train from nothing instead of fine-tuning the shipped model");
  demo->add_option("--sensor", f->sensor, SensorFlagHelp())->capture_default_str();
  f->workspace.Add(demo);
  demo->callback([f] { DemoCommand(*f); });
}

}  // namespace form2fit::apps
