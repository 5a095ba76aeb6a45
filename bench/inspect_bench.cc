// form2fit inspect's answers (issue 15: "a click answers within 100 ms on this machine for the
// fruits kit; opening an evaluation folder of 40 trials takes under 2 s"), through the Inspector's
// API without HTTP (loopback adds well under a millisecond). Run:
//   build/form2fit_bench --benchmark_filter=Inspect

#include <filesystem>
#include <thread>

#include <benchmark/benchmark.h>
#include <fmt/format.h>

#include "form2fit/common/json.h"
#include "form2fit/eval/cell.h"
#include "form2fit/eval/runner.h"
#include "form2fit/inspect/inspector.h"
#include "form2fit/kits/kit_model.h"
#include "form2fit/nn/model.h"
#include "form2fit/perception/heightmap.h"
#include "form2fit/planning/planner.h"

namespace form2fit::inspect {
namespace {

namespace fs = std::filesystem;

const fs::path kWork = fs::temp_directory_path() / "form2fit_inspect_bench";

/// A fruits scene of the simulated cell (seed 3) as `plan --heightmap` reads it.
fs::path FruitsHeightmap() {
  const fs::path dir = kWork / "scene";
  const nn::Model model = nn::Model::Load("fruits");
  eval::RunOptions o;
  o.seed = 3;
  o.workspace = model.info().workspace;
  eval::Cell cell(kits::LoadKits("fruits", geometry::Workspace(o.workspace)), o);
  perception::WriteHeightmap(dir, "heightmap", cell.Observe().heightmap);
  return dir;
}

/// One click on an object pixel of the correspondence view (the scene's networks already run, as
/// after the page's first view of it): the distances at 20 turns, the search with that pick, the
/// JSON; and the distance strip PNG the page then loads.
void BM_InspectClick(benchmark::State& state) {
  Sources s;
  s.model = "fruits";
  s.heightmap = FruitsHeightmap();
  Inspector inspector(s);
  // Two pixels in turn: each click is a new one (the strip reuses its click's distances).
  const Params clicks[2] = {{{"scene", "heightmap"}, {"row", "310.5"}, {"col", "400.5"}, {"planner", "paper"}},
                            {{"scene", "heightmap"}, {"row", "306.5"}, {"col", "396.5"}, {"planner", "paper"}}};
  if (inspector.Api("correspond", clicks[0]).status != 200) state.SkipWithError("the click failed");
  int i = 0;
  for (auto _ : state) {
    const Params& click = clicks[++i % 2];
    benchmark::DoNotOptimize(inspector.Api("correspond", click).body.size());
    benchmark::DoNotOptimize(inspector.Api("correspond.png", click).body.size());
  }
  state.SetLabel(fmt::format("fruits, cpu profile, {} cores", std::thread::hardware_concurrency()));
}
BENCHMARK(BM_InspectClick)->Unit(benchmark::kMillisecond)->UseRealTime();

/// Opening an evaluation folder: reading and indexing success.json of 40 trials (one real
/// 8-step fruits trial of the paper's planner, its plans included, repeated) with a new Inspector
/// each time, as a fresh page load of a new server does.
void BM_InspectOpenEvaluation(benchmark::State& state) {
  const fs::path dir = kWork / "eval40";
  {
    const nn::Model model = nn::Model::Load("fruits");
    eval::RunOptions o;
    o.trials = 1;
    o.seed = 3;
    o.workspace = model.info().workspace;
    const eval::TrialReport one =
        eval::RunTrials(kits::LoadKits("fruits", geometry::Workspace(o.workspace)), eval::Form2FitPolicyFactory(model, planning::PlannerPreset("paper")), o);
    Json j = one.ToJson(true);
    const Json trial = j["per_trial"][0];
    j["per_trial"] = Json::array();
    for (int t = 0; t < 40; ++t) {
      Json copy = trial;
      copy["trial"] = t;
      j["per_trial"].push_back(copy);
    }
    fs::create_directories(dir);
    WriteJsonFile(dir / "success.json", j);
  }
  Sources s;
  s.eval = dir;
  for (auto _ : state) {
    Inspector inspector(s);
    benchmark::DoNotOptimize(inspector.Api("eval", {}).body.size());
  }
  state.SetLabel(fmt::format("40 trials, success.json {:.1f} MB", fs::file_size(dir / "success.json") / 1e6));
}
BENCHMARK(BM_InspectOpenEvaluation)->Unit(benchmark::kMillisecond)->UseRealTime();

}  // namespace
}  // namespace form2fit::inspect
