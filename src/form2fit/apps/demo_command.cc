#include <memory>

#include <fmt/format.h>

#include "form2fit/apps/commands.h"
#include "form2fit/common/strings.h"
#include "form2fit/sim/scene_snapshot.h"
#include "form2fit/sim/trials.h"

namespace form2fit::apps {
namespace {

struct DemoFlags {
  std::string out = "out/demo";
  int trials = 2;
  uint64_t seed = 0;
  std::string kits;  // empty: the whole library
};

// Until the learning stages land, the demo shows the cell: a rendered scene and the scripted
// oracle and random policies on every library kit.
void DemoCommand(const DemoFlags& f) {
  const geometry::Workspace ws;
  const std::vector<std::string> names = f.kits.empty() ? sim::ListKits() : SplitCommaList(f.kits);
  fmt::print("form2fit demo: the simulated kitting cell (seed {}, {} trials per kit and policy)\n\n", f.seed, f.trials);
  {
    Rng rng = MakeRng(f.seed);
    sim::SceneOptions opt;
    opt.objects_seated = false;
    sim::World world(sim::SampleScene(sim::LoadKits("fruits", ws), ws, opt, rng));
    world.Settle();
    sim::SimCamera camera(world, {}, f.seed);
    sim::WriteSceneSnapshot(world, camera, std::filesystem::path(f.out) / "scene");
  }
  fmt::print("{:<16} {:>7} {:>8} {:>8} {:>8}\n", "kit", "objects", "oracle", "random", "seconds");
  double oracle_sum = 0;
  for (size_t k = 0; k < names.size(); ++k) {
    const auto kits = sim::LoadKits(names[k], ws);
    sim::TrialOptions opt;
    opt.trials = f.trials;
    opt.seed = f.seed;
    const Json oracle = sim::RunTrials(kits, "oracle", opt);
    const Json random = sim::RunTrials(kits, "random", opt);
    oracle_sum += oracle["success_rate"].get<double>();
    fmt::print("{:<16} {:>7} {:>8.2f} {:>8.2f} {:>8.1f}\n", names[k], kits[0].slots.size(), oracle["success_rate"].get<double>(),
               random["success_rate"].get<double>(), oracle["seconds"].get<double>() + random["seconds"].get<double>());
    std::fflush(stdout);
  }
  fmt::print("\nmean oracle success {:.2f} over {} kits (kit poses random, yaw within +-120 deg; objects loose in the object half)\n",
             oracle_sum / std::max<size_t>(1, names.size()), names.size());
  fmt::print("pictures: {}/scene/preview.png (heightmap: gray above, height below), and the camera frame and heightmap files beside it\n", f.out);
  fmt::print("not yet in the demo: disassembly collection, training, learned assembly (see the open issues)\n");
}

}  // namespace

void AddDemoCommand(CLI::App& app) {
  auto f = std::make_shared<DemoFlags>();
  CLI::App* demo = app.add_subcommand("demo", "Show the whole system on the embedded simulated cell");
  demo->add_option("--out", f->out, "Folder for the pictures")->capture_default_str();
  demo->add_option("--trials", f->trials, "Trials per kit and policy")->capture_default_str();
  demo->add_option("--seed", f->seed, "Random seed")->capture_default_str();
  demo->add_option("--kit", f->kits, "Comma list of kits (default: the whole library)");
  demo->callback([f] { DemoCommand(*f); });
}

}  // namespace form2fit::apps
