#include <iostream>
#include <memory>

#include <fmt/format.h>

#include "form2fit/apps/commands.h"
#include "form2fit/apps/planner_flags.h"
#include "form2fit/apps/workspace_flags.h"
#include "form2fit/common/error.h"
#include "form2fit/learn/learn.h"
#include "form2fit/kits/kit_model.h"

namespace form2fit::apps {
namespace {

struct LearnFlags {
  std::string kit, out;
  learn::LearnOptions options;
  bool json = false;
  WorkspaceFlags workspace;
};

void LearnCommand(const LearnFlags& f) {
  learn::LearnOptions options = f.options;
  options.workspace = f.workspace.Config();
  const auto kits = kits::LoadKits(f.kit, geometry::Workspace(options.workspace));
  if (kits.size() != 1) throw InputError(fmt::format("--kit '{}': learn takes one kit", f.kit));
  const Json state = learn::Learn(kits[0], f.kit, f.out, options, [](const std::string& line) { fmt::print(stderr, "{}\n", line); });
  if (f.json) {
    std::cout << state.dump(2) << "\n";
    return;
  }
  const Json& stages = state["stages"];
  fmt::print("## learn: `{}` -> `{}` (commit {})\n\n", f.kit, f.out, state.value("commit", ""));
  const Json& c = stages["collect"];
  fmt::print("- data: {} sequences, {} disassembly steps, suction sealed {:.2f} ({:.0f} s)\n", c.value("sequences", 0), c.value("steps", 0),
             c.value("suction_success_rate", 0.0), c.value("seconds", 0.0));
  const Json& t = stages["train"];
  std::string nets;
  for (const auto& [net, m] : t["per_net"].items())
    nets += fmt::format("{}{} {} steps{}", nets.empty() ? "" : ", ", net, m.value("steps", 0), m.value("stopped_early", false) ? " (budget)" : "");
  fmt::print("- training: {} ({:.0f} s)\n", nets, t.value("seconds", 0.0));
  if (!stages.contains("evaluate")) return;
  const Json& e = stages["evaluate"];
  fmt::print("\n| planner | success on {} held-out trials (seed {}, {}) | 95% interval |\n|---|---|---|\n", e["trials"].get<int>(),
             e["seed"].get<uint64_t>(), e["sensor"].get<std::string>());
  for (const auto& [name, p] : e["planners"].items())
    fmt::print("| {} | {:.3f} ({} placements) | [{:.2f}, {:.2f}] |\n", name, p["success_rate"].get<double>(), p["placements"].get<int>(),
               p["ci95"][0].get<double>(), p["ci95"][1].get<double>());
  fmt::print("\nreports: {}/evaluation.json; the model: {}/model.json\n", f.out, f.out);
}

}  // namespace

void AddLearnCommand(CLI::App& app) {
  auto f = std::make_shared<LearnFlags>();
  CLI::App* cmd = app.add_subcommand("learn",
                                     "From a kit to a model: disassembly data, the three networks, held-out test trials (kill and rerun "
                                     "continues)");
  cmd->add_option("--kit", f->kit, "Kit name or file (one kit; `kits make` writes one)")->required();
  cmd->add_option("--out", f->out, "Folder for the data, the model and the reports (the model directory)")->required();
  cmd->add_option("--sequences", f->options.sequences, "Disassembly sequences to collect")->capture_default_str();
  cmd->add_option("--minutes", f->options.minutes,
                  "Budget for the whole run; training ends each network at a checkpoint once its share is used, and without --steps the "
                  "matching network trains until the budget ends (0: none)")
      ->capture_default_str();
  cmd->add_option("--steps", f->options.steps, "Optimiser steps per network (default: the profile's)");
  cmd->add_option("--seed", f->options.seed, "Collection and training seed (development seeds, below 1000)")->capture_default_str();
  cmd->add_option("--sensor", f->options.sensor, SensorFlagHelp())->capture_default_str();
  f->workspace.Add(cmd);
  cmd->add_option("--profile", f->options.profile, "Network sizes: cpu (2-core machines) or paper (GPU)")->capture_default_str();
  cmd->add_option("--workers", f->options.workers, "Collection workers (the data does not depend on them)")->capture_default_str();
  cmd->add_option("--threads", f->options.threads, "libtorch threads for training (default: all cores)");
  cmd->add_option("--eval-trials", f->options.eval_trials, "Held-out test trials per planner at the end (0: none)")->capture_default_str();
  cmd->add_flag("--json", f->json, "Print learn.json");
  cmd->callback([f] { LearnCommand(*f); });
}

}  // namespace form2fit::apps
