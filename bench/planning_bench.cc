// The planner's matching step (issue: "at most 10 ms for 100 x 100 candidates x 20 rotations on
// one core"). Run: taskset -c 1 build/form2fit_bench --benchmark_filter=Planner
// And one full plan with a shipped model (networks + planner): --benchmark_filter=FullPlan

#include <filesystem>
#include <random>
#include <thread>

#include <benchmark/benchmark.h>
#include <fmt/format.h>

#include "form2fit/planning/planner.h"
#include "form2fit/common/random.h"
#include "form2fit/nn/model.h"
#include "form2fit/perception/heightmap.h"
#include "form2fit/planning/test/random_descriptors.h"
#include "form2fit/sim/kit_model.h"
#include "form2fit/sim/scene.h"
#include "form2fit/sim/sim_camera.h"
#include "form2fit/sim/world.h"

namespace form2fit::planning {
namespace {

using testing::RandomMap;

/// range(0) candidates per map, range(1) descriptor length (16: cpu profile, 64: paper),
/// range(2) the patch radius, on the
/// paper profile's 360 x 232 half for both (the resolution only changes the gather).
void BM_PlannerMatchCandidates(benchmark::State& state) {
  std::mt19937 gen(1);
  const int n = static_cast<int>(state.range(0)), dim = static_cast<int>(state.range(1)), rows = 360, cols = 232;
  const nn::DescriptorMap object = RandomMap(rows, cols, dim, gen);
  nn::KitDescriptorSet kit;
  kit.window.centre = {rows / 2, cols / 2};
  kit.window.size = 432;  // the half's diagonal: the largest window
  for (int k = 0; k < 20; ++k) kit.rotations.push_back(RandomMap(kit.window.size, kit.window.size, dim, gen));
  std::uniform_int_distribution<int> r(0, rows - 1), c(0, cols - 1);
  std::vector<Candidate> picks, places;
  for (int i = 0; i < n; ++i) {
    picks.push_back({Eigen::Vector2i(r(gen), c(gen)), 1});
    places.push_back({Eigen::Vector2i(r(gen), c(gen)), 1});
  }
  const int patch = static_cast<int>(state.range(2));
  for (auto _ : state) benchmark::DoNotOptimize(MatchCandidates(object, kit, picks, places, patch).distance);
  state.SetLabel(fmt::format("{} x {} x 20 rotations, d = {}, patch radius {}", n, n, dim, patch));
}
// {candidates, descriptor length, patch radius (0: single pixels; the planner's default is 6)}
BENCHMARK(BM_PlannerMatchCandidates)->Args({100, 16, 0})->Args({100, 64, 0})->Args({400, 16, 0})->Args({100, 16, 6})->Args({400, 16, 6})
    ->Unit(benchmark::kMillisecond);

}  // namespace
}  // namespace form2fit::planning

namespace form2fit::planning {
namespace {

/// One full plan (issue: at most 300 ms with the cpu profile on 2 cores): the shipped model's
/// three networks on a simulated heightmap of the kit (range(0): 0 fruits, 1 tape-runner) with
/// its objects loose, then the planner with its defaults. Run on a free machine:
/// build/form2fit_bench --benchmark_filter=FullPlan
void BM_FullPlan(benchmark::State& state) {
  nn::SetThreads();  // as the CLI does
  const std::string kit_name = state.range(0) == 0 ? "fruits" : "tape-runner";
  const nn::Model model = nn::Model::Load(std::filesystem::path(FORM2FIT_SOURCE_DIR) / "models" / kit_name);
  const geometry::Workspace ws;
  Rng rng = MakeRng(1, 0);
  sim::World world(sim::SampleScene({sim::LoadKit(std::filesystem::path(FORM2FIT_SOURCE_DIR) / "kits" / (kit_name + ".json"))}, ws, {}, rng));
  world.Settle();
  sim::SimCamera camera(world);
  const perception::Heightmap hm = perception::ComputeHeightmap(camera.Capture(), ws);
  for (auto _ : state) benchmark::DoNotOptimize(PlanStep(model, hm, ws).distance);
  state.SetLabel(fmt::format("{}, cpu profile, {} cores", kit_name, std::thread::hardware_concurrency()));
}
BENCHMARK(BM_FullPlan)->Arg(0)->Arg(1)->Unit(benchmark::kMillisecond)->UseRealTime();

}  // namespace
}  // namespace form2fit::planning
