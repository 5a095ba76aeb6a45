// The planner's matching step (issue: "at most 10 ms for 100 x 100 candidates x 20 rotations on
// one core"). Run: taskset -c 1 build/form2fit_bench --benchmark_filter=Planner

#include <random>

#include <benchmark/benchmark.h>
#include <fmt/format.h>

#include "form2fit/planning/planner.h"
#include "form2fit/planning/test/random_descriptors.h"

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
