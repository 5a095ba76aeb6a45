#include <chrono>
#include <memory>

#include <fmt/format.h>

#include "form2fit/apps/commands.h"
#include "form2fit/apps/planner_flags.h"
#include "form2fit/apps/workspace_flags.h"
#include "form2fit/common/error.h"
#include "form2fit/common/progress.h"
#include "form2fit/common/statistics.h"
#include "form2fit/eval/paper_figures.h"
#include "form2fit/learn/demo.h"

namespace form2fit::apps {
namespace {

namespace fs = std::filesystem;

struct DemoFlags {
  learn::DemoOptions options;
  std::string kit = "fruits";
  std::string out = "out/demo";
  WorkspaceFlags workspace;
};

double Since(std::chrono::steady_clock::time_point t) { return std::chrono::duration<double>(std::chrono::steady_clock::now() - t).count(); }

// The whole idea on one kit (learn/demo.h), with a line per stage and the table at the end.
void DemoCommand(const DemoFlags& f) {
  const auto t0 = std::chrono::steady_clock::now();
  learn::DemoOptions o = f.options;
  o.out = f.out;
  if (f.workspace.Given()) o.workspace = f.workspace.Config();
  const auto kits = kits::LoadKits(f.kit, geometry::Workspace(f.workspace.Config()));
  if (kits.size() != 1) throw InputError(fmt::format("--kit '{}': the demo runs on one kit", f.kit));
  const kits::KitModel& kit = kits[0];
  const learn::DemoSetup setup = learn::PlanDemo(kit, o);
  fmt::print("form2fit demo on the simulated cell: kit {}, seed {}, sensor {}\n\n", kit.name, o.seed, setup.camera.sensor.name);

  std::unique_ptr<Progress> bar;
  std::string stage_now;
  learn::DemoProgress progress;
  progress.start = [&](const std::string& stage, int total) {
    stage_now = stage;
    if (stage == "collect") {
      fmt::print("1. collect: {} disassembly sequences with the kit affixed (exploration, no labels)\n", total);
      bar = std::make_unique<Progress>("sequences", total);
    } else if (stage == "train") {
      fmt::print("2. train: {} ({} steps per network, cpu profile)\n",
                 setup.fine_tune ? "fine-tune the shipped model " + setup.shipped.string() : "from scratch", setup.training.train.steps);
    } else {
      if (stage == "trials full")
        fmt::print("3. assemble: {} trials, kit yaw within +-120 deg, objects within +-180 deg (kit fixed during collection)\n", total);
      bar = std::make_unique<Progress>(stage == "trials full" ? "trials (full planner)" : "trials (paper's planner)", total);
    }
  };
  progress.update = [&](int done, double rate) {
    if (bar) bar->Update(done, rate > 0 ? fmt::format("success {:.2f}", rate) : "");
  };
  progress.finish = [&] {
    if (bar) bar->Finish();
    bar.reset();
    if (stage_now == "train") fmt::print("\n");
  };
  progress.collected = [](const collect::CollectionStats& cs) {
    fmt::print("   {} steps, suction sealed {} of {} attempts, kit reset by rewinding in {} of {} sequences ({:.0f} s)\n\n", cs.steps,
               cs.suction_successes, cs.suction_attempts, cs.resets_by_rewind, cs.sequences, cs.seconds);
  };
  const learn::DemoResult r = learn::RunDemo(kit, setup, progress);

  const auto paper = eval::PaperSuccess(kit.name, false);
  auto cell = [](const eval::TrialReport& t) {
    const Interval ci = t.ci95();
    return fmt::format("{:.2f} [{:.2f}, {:.2f}]", t.success_rate(), ci.lo, ci.hi);
  };
  fmt::print("\n| {} ({} trials, sensor {}) | Form2Fit, full planner | Form2Fit, paper's planner | paper (real robot) |\n|---|---|---|---|\n",
             kit.name, setup.trials.trials, setup.camera.sensor.name);
  const auto per_full = r.full.per_object(), per_paper = r.paper.per_object();
  for (size_t i = 0; i < per_full.size(); ++i)
    fmt::print("| {} | {:.2f} | {:.2f} | |\n", std::get<0>(per_full[i]), double(std::get<1>(per_full[i])) / std::get<2>(per_full[i]),
               double(std::get<1>(per_paper[i])) / std::get<2>(per_paper[i]));
  fmt::print("| **mean** | **{}** | **{}** | {} |\n", cell(r.full), cell(r.paper), paper ? fmt::format("{:.2f}", *paper) : "-");
  fmt::print("| oracle (ground truth), same trials and judge | {} | | |\n| random | {} | | |\n\n", cell(r.oracle), cell(r.random));
  fmt::print("Success: each object's first placement (95% Wilson intervals over {} placements). Development seed {}: for reported\n"
             "figures use eval success on held-out seeds (>= 1000), docs/RESULTS.md.\n\n",
             r.full.placements(), setup.trials.seed);
  fmt::print("pictures:\n  {}/scene/preview.png            the cell's heightmap (gray above, height below)\n", f.out);
  fmt::print("  {}/assembly/step_NN_plan.png    chosen pick (circle), place (cross) and turn on the heightmap\n", f.out);
  fmt::print("  {}/assembly/step_NN_maps.png    place (kit half) and suction (object half) probabilities\n", f.out);
  fmt::print("data: {}; model: {} (train_log.csv); {:.0f} s in all\n", setup.data.string(), setup.model.string(), Since(t0));
}

}  // namespace

void AddDemoCommand(CLI::App& app) {
  auto f = std::make_shared<DemoFlags>();
  CLI::App* demo = app.add_subcommand("demo", "The whole idea on the simulated cell: collect by disassembly, learn, assemble");
  demo->add_option("--out", f->out, "Folder for data, model and pictures")->capture_default_str();
  demo->add_option("--kit", f->kit, "Training kit")->capture_default_str();
  demo->add_option("--trials", f->options.trials, "Assembly trials")->capture_default_str();
  demo->add_option("--sequences", f->options.sequences,
                   fmt::format("Disassembly sequences (default {} to fine-tune, {} from scratch)", learn::kFineTuneSequences, learn::kScratchSequences));
  demo->add_option("--steps", f->options.steps,
                   fmt::format("Training steps per network (default {} to fine-tune, the cpu profile's from scratch)", learn::kFineTuneSteps));
  demo->add_option("--seed", f->options.seed, "Random seed")->capture_default_str();
  demo->add_flag("--from-scratch", f->options.from_scratch, "Train from nothing instead of fine-tuning the shipped model");
  demo->add_option("--sensor", f->options.sensor, SensorFlagHelp())->capture_default_str();
  f->workspace.Add(demo);
  demo->callback([f] { DemoCommand(*f); });
}

}  // namespace form2fit::apps
