// Throughput of the networks (issue: "samples/s, forward and backward, per network and profile"),
// and the memory layout that decides which convolution kernels libtorch picks.
// Run: build/form2fit_bench --benchmark_filter=Net   (threads: all cores unless F2F_THREADS is set)

#include <cstdlib>

#include <benchmark/benchmark.h>
#include <fmt/format.h>

#include "form2fit/common/memory.h"
#include "form2fit/nn/model.h"
#include "form2fit/nn/networks.h"

namespace form2fit::nn {
namespace {

const char* const kProfiles[] = {"cpu", "paper"};

/// F2F_THREADS=N pins the thread count; otherwise as the CLI (model.h SetThreads).
void UseBenchThreads() {
  KeepFreedMemoryForReuse();  // as the CLI does
  const char* env = std::getenv("F2F_THREADS");
  SetThreads(env ? std::atoi(env) : 0);
}

NetworkOptions Options(const benchmark::State& state) {
  NetworkOptions o = ProfileNetworkOptions(kProfiles[state.range(0)]);
  o.channels_last = state.range(1) != 0;
  return o;
}

torch::Tensor KitHalfBatch(const NetworkOptions& o, int batch) {
  return Normalise(torch::rand({batch, kInputChannels, 360 / o.downsample, 232 / o.downsample}), Normalisation{0.3, 0.2, 0.01, 0.01},
                   o.channels_last);
}

void Label(benchmark::State& state, const NetworkOptions& o, int images) {
  state.SetLabel(fmt::format("{} {}", o.profile, o.channels_last ? "channels-last" : "NCHW"));
  state.counters["images/s"] = benchmark::Counter(static_cast<double>(images) * state.iterations(), benchmark::Counter::kIsRate);
}

/// One optimiser step of a map network (suction or place) on a batch of kit halves.
void BM_NetMapTrainStep(benchmark::State& state) {
  UseBenchThreads();
  const NetworkOptions o = Options(state);
  const int batch = static_cast<int>(state.range(2));
  Fcn net = MakeMapNetwork(o);
  torch::optim::Adam opt(net->parameters());
  const torch::Tensor x = KitHalfBatch(o, batch);
  for (auto _ : state) {
    const torch::Tensor loss = net(x).mean();
    opt.zero_grad();
    loss.backward();
    opt.step();
  }
  Label(state, o, batch);
}

/// One optimiser step of the matching network: the object half and the kit half at
/// rotations_per_sample rotations (the cpu profile trains on 4 of the 20).
void BM_NetMatchingTrainStep(benchmark::State& state) {
  UseBenchThreads();
  const NetworkOptions o = Options(state);
  const int images = static_cast<int>(state.range(2));
  Fcn net = MakeMatchingNetwork(o);
  torch::optim::Adam opt(net->parameters());
  const torch::Tensor x = KitHalfBatch(o, images);
  for (auto _ : state) {
    const torch::Tensor loss = net(x).pow(2).mean();
    opt.zero_grad();
    loss.backward();
    opt.step();
  }
  Label(state, o, images);
}

/// What one plan needs: suction and place maps and the descriptors of the object half and of the
/// kit half at all 20 rotations (inference, no gradients).
void BM_NetPlanForward(benchmark::State& state) {
  UseBenchThreads();
  const NetworkOptions o = Options(state);
  Fcn map = MakeMapNetwork(o), match = MakeMatchingNetwork(o);
  map->eval();
  match->eval();
  torch::NoGradGuard no_grad;
  const torch::Tensor two = KitHalfBatch(o, 2), kit = KitHalfBatch(o, o.rotations + 1);
  for (auto _ : state) {
    benchmark::DoNotOptimize(map(two).data_ptr());
    benchmark::DoNotOptimize(match(kit).data_ptr());
  }
  Label(state, o, 2 + o.rotations + 1);
}

// {profile, channels_last, batch}
BENCHMARK(BM_NetMapTrainStep)->Args({0, 1, 4})->Args({0, 0, 4})->Args({0, 1, 1})->Args({1, 1, 1})->Unit(benchmark::kMillisecond)->UseRealTime();
BENCHMARK(BM_NetMatchingTrainStep)->Args({0, 1, 20})->Args({0, 0, 20})->Args({0, 1, 5})->Unit(benchmark::kMillisecond)->UseRealTime();
BENCHMARK(BM_NetPlanForward)->Args({0, 1, 0})->Args({0, 0, 0})->Args({1, 1, 0})->Unit(benchmark::kMillisecond)->UseRealTime();

}  // namespace
}  // namespace form2fit::nn
