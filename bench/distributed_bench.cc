// The all-reduce of data-parallel training (nn/process_group.h) on loopback: the time to sum one
// network's gradients over 2 ranks (threads of this process, one RankGroup each, Gloo over
// 127.0.0.1), at the cpu profile's 0.46M and the paper profile's 7.3M parameters, in the 4 MB
// buckets the trainer uses. Run: build/form2fit_bench --benchmark_filter=AllReduce

#include <thread>

#include <benchmark/benchmark.h>
#include <fmt/format.h>

#include "form2fit/nn/networks.h"
#include "form2fit/nn/options.h"
#include "form2fit/nn/process_group.h"

namespace form2fit::nn {
namespace {

constexpr int kIterations = 20;
constexpr int64_t kBucketBytes = 4 << 20;  // as the trainer's buckets

/// Two ranks of one run as two groups of this process on loopback (rank 0's and rank 1's).
std::pair<std::unique_ptr<RankGroup>, std::unique_ptr<RankGroup>> LoopbackRanks() {
  RankEnv env;
  env.world_size = 2;
  env.master_port = FreeLoopbackPort();
  RankEnv env1 = env;
  env1.rank = 1;
  std::unique_ptr<RankGroup> g1;
  std::thread joiner([&] { g1 = std::make_unique<RankGroup>(env1, std::chrono::seconds(60)); });
  auto g0 = std::make_unique<RankGroup>(env, std::chrono::seconds(60));
  joiner.join();
  return {std::move(g0), std::move(g1)};
}

/// Sums a network's gradients (range 0: profile cpu or paper) over 2 loopback ranks.
void BM_AllReduceGradients(benchmark::State& state) {
  const NetworkOptions o = ProfileNetworkOptions(state.range(0) == 0 ? "cpu" : "paper");
  torch::set_num_threads(1);
  Fcn nets[2] = {MakeMatchingNetwork(o), MakeMatchingNetwork(o)};
  for (Fcn& n : nets)
    for (auto& p : n->parameters()) p.mutable_grad() = torch::randn_like(p);
  const auto ranks = LoopbackRanks();  // (no structured bindings: the lambdas below capture them)
  RankGroup &g0 = *ranks.first, &g1 = *ranks.second;
  GradientBuckets b0(nets[0]->parameters(), kBucketBytes), b1(nets[1]->parameters(), kBucketBytes);
  std::thread peer([&] {
    for (int i = 0; i < kIterations; ++i) b1.AllReduce(g1);
  });
  for (auto _ : state) b0.AllReduce(g0);
  peer.join();
  const double bytes = static_cast<double>(ParameterCount(*nets[0])) * sizeof(float);
  state.SetLabel(fmt::format("{}: {:.1f} MB in {} buckets", o.profile, bytes / 1e6, b0.size()));
  state.counters["MB/s"] = benchmark::Counter(bytes / 1e6 * state.iterations(), benchmark::Counter::kIsRate);
}
BENCHMARK(BM_AllReduceGradients)->Arg(0)->Arg(1)->Iterations(kIterations)->Unit(benchmark::kMillisecond)->UseRealTime();

/// One small all-reduce over 2 loopback ranks: a batch normalisation's statistics (2c + 1 doubles,
/// c = 16: the cpu profile's first stage), the latency each of a step's ~40 such calls pays.
void BM_AllReduceLatency(benchmark::State& state) {
  torch::set_num_threads(1);
  const auto ranks = LoopbackRanks();  // (no structured bindings: the lambdas below capture them)
  RankGroup &g0 = *ranks.first, &g1 = *ranks.second;
  constexpr int kCalls = 500;
  std::thread peer([&] {
    torch::Tensor t = torch::zeros({33}, torch::kFloat64);
    for (int i = 0; i < kCalls; ++i) g1.SumInPlace(t);
  });
  torch::Tensor t = torch::zeros({33}, torch::kFloat64);
  for (auto _ : state) g0.SumInPlace(t);
  peer.join();
}
BENCHMARK(BM_AllReduceLatency)->Iterations(500)->Unit(benchmark::kMicrosecond)->UseRealTime();

}  // namespace
}  // namespace form2fit::nn
