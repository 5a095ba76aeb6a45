// The planner's matching step (issue: "at most 10 ms for 100 x 100 candidates x 20 rotations on
// one core"). Run: taskset -c 1 build/form2fit_bench --benchmark_filter=Planner
// And one full plan with a shipped model (networks + planner): --benchmark_filter=FullPlan

#include <filesystem>
#include <random>
#include <thread>

#include <benchmark/benchmark.h>
#include <fmt/format.h>

#include "form2fit/planning/planner.h"
#include "form2fit/planning/row_dots.h"
#include "form2fit/common/memory.h"
#include "form2fit/common/random.h"
#include "form2fit/nn/model.h"
#include "form2fit/perception/heightmap.h"
#include "form2fit/planning/test/random_descriptors.h"
#include "form2fit/kits/kit_model.h"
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

/// The planner's product alone at a fruits plan's size (30 picks x 85 patch offsets x 16, against
/// 400 places) on one thread: range(0) 0 Eigen's product (the baseline x86-64 build), 1 the AVX2 +
/// FMA kernel (skipped on a CPU without them).
void BM_RowDots(benchmark::State& state) {
  std::mt19937 gen(2);
  std::normal_distribution<float> g(0.f, 1.f);
  const int m = 30, n = 400, k = 85 * 16;
  std::vector<float> a(static_cast<size_t>(m) * k), b(static_cast<size_t>(n) * k), out(static_cast<size_t>(m) * n);
  for (float& x : a) x = g(gen);
  for (float& x : b) x = g(gen);
  const bool avx2 = state.range(0) == 1;
  if (avx2 && !RowDotsUsesAvx2()) {
    state.SkipWithError("no AVX2 and FMA on this CPU");
    return;
  }
  for (auto _ : state) {
    (avx2 ? RowDotsAvx2 : RowDotsPortable)(a.data(), m, b.data(), n, k, out.data());
    benchmark::DoNotOptimize(out.data());
  }
  state.SetLabel(fmt::format("{} x {} x {}, {}", m, n, k, avx2 ? "AVX2 + FMA" : "Eigen"));
  state.counters["GMAC/s"] = benchmark::Counter(static_cast<double>(m) * n * k, benchmark::Counter::kIsIterationInvariantRate, benchmark::Counter::kIs1000);
}
BENCHMARK(BM_RowDots)->Arg(0)->Arg(1)->Unit(benchmark::kMillisecond);

}  // namespace
}  // namespace form2fit::planning

namespace form2fit::planning {
namespace {

/// One full plan (issue: at most 300 ms with the cpu profile on 2 cores): the shipped model's
/// three networks on a simulated heightmap of the kit (range(0): 0 fruits, 1 tape-runner) with
/// its objects loose, then the planner with its defaults. Run on a free machine:
/// The shipped model of a kit and a simulated heightmap of that kit with its objects loose.
struct PlanInput {
  std::string kit_name;
  nn::Model model;
  geometry::Workspace ws;
  perception::Heightmap heightmap;
};
PlanInput MakePlanInput(int64_t kit) {
  KeepFreedMemoryForReuse();  // as the CLI does
  nn::SetThreads();
  const std::string kit_name = kit == 0 ? "fruits" : "tape-runner";
  const std::filesystem::path root(FORM2FIT_SOURCE_DIR);
  nn::Model model = nn::Model::Load(root / "models" / kit_name);
  const geometry::Workspace ws;
  Rng rng = MakeRng(1, 0);
  sim::World world(sim::SampleScene({kits::LoadKit(root / "kits" / (kit_name + ".json"))}, ws, {}, rng));
  world.Settle();
  sim::SimCamera camera(world);
  perception::Heightmap hm = perception::ComputeHeightmap(camera.Capture(), ws);
  return {kit_name, std::move(model), ws, std::move(hm)};
}

/// range(1): the planner preset, 0 full (the default), 1 paper (the paper's planner alone).
/// build/form2fit_bench --benchmark_filter=FullPlan
void BM_FullPlan(benchmark::State& state) {
  const PlanInput in = MakePlanInput(state.range(0));
  const std::string planner = state.range(1) == 0 ? "full" : "paper";
  const PlannerOptions options = PlannerPreset(planner);
  for (auto _ : state) benchmark::DoNotOptimize(PlanStep(in.model, in.heightmap, in.ws, options).distance);
  state.SetLabel(fmt::format("{}, {} planner, cpu profile, {} cores", in.kit_name, planner, std::thread::hardware_concurrency()));
}
BENCHMARK(BM_FullPlan)->ArgsProduct({{0, 1}, {0, 1}})->Unit(benchmark::kMillisecond)->UseRealTime();

/// Where a full plan's time goes: one of its four network forwards (range(1): 0 suction on the
/// object half, 1 place on the kit half, 2 matching on the object half, 3 matching on the kit
/// window at every rotation), on the input of BM_FullPlan (range(0): 0 fruits, 1 tape-runner).
/// build/form2fit_bench --benchmark_filter=PlanForward
void BM_PlanForward(benchmark::State& state) {
  const PlanInput in = MakePlanInput(state.range(0));
  const perception::Heightmap kit = perception::KitHalf(in.heightmap, in.ws), object = perception::ObjectHalf(in.heightmap, in.ws);
  const int64_t stage = state.range(1);
  static const char* const kNames[] = {"suction, object half", "place, kit half", "matching, object half", "matching, kit window x rotations"};
  for (auto _ : state) {
    if (stage == 0) benchmark::DoNotOptimize(in.model.SuctionLogits(object).data);
    if (stage == 1) benchmark::DoNotOptimize(in.model.PlaceLogits(kit).data);
    if (stage == 2) benchmark::DoNotOptimize(in.model.ObjectDescriptors(object).data.data());
    if (stage == 3) benchmark::DoNotOptimize(in.model.KitDescriptors(kit).rotations.size());
  }
  const nn::KitDescriptorSet kit_set = in.model.KitDescriptors(kit);
  const std::string window = fmt::format(" ({} x {} pixels, {} rotations)", kit_set.window.size, kit_set.window.size, kit_set.rotations.size());
  state.SetLabel(fmt::format("{}: {}{}", in.kit_name, kNames[stage], stage == 3 ? window : ""));
}
BENCHMARK(BM_PlanForward)->ArgsProduct({{0, 1}, {0, 1, 2, 3}})->Unit(benchmark::kMillisecond)->UseRealTime();

}  // namespace
}  // namespace form2fit::planning
