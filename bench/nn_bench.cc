// Throughput of the networks (issue: "samples/s, forward and backward, per network and profile"),
// and the memory layout that decides which convolution kernels libtorch picks.
// Run: build/form2fit_bench --benchmark_filter=Net   (threads: all cores unless F2F_THREADS is set)

#include <cstdlib>

#include <benchmark/benchmark.h>
#include <fmt/format.h>

#include "form2fit/common/memory.h"
#include "form2fit/nn/losses.h"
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

/// The placement cross-entropy's scores of one training pair, forward and backward: its anchors
/// (range 1) slid over its 4 forwarded kit images of side S (range 0; the cpu profile's 20-pixel
/// radius on a 4-pixel grid, 16-float descriptors), the step's descriptors one tensor as in
/// training (trainer.cc MatchStep).
void BM_PlacementScoresPair(benchmark::State& state) {
  UseBenchThreads();
  const int S = static_cast<int>(state.range(0)), anchors = static_cast<int>(state.range(1)), K = 4, d = 16;
  const torch::Tensor desc0 = torch::randn({1 + K, d, S, S}).contiguous(torch::MemoryFormat::ChannelsLast);
  std::vector<std::vector<Eigen::Vector2i>> pixels(static_cast<size_t>(anchors));
  for (int a = 0; a < anchors; ++a) {
    pixels[a].emplace_back(S / 2 + 2 * a, S / 2);
    for (int r = S / 2 - 12; r <= S / 2 + 12; ++r)
      for (int c = S / 2 - 12; c <= S / 2 + 12; ++c) pixels[a].emplace_back(r, c);
  }
  for (auto _ : state) {
    const torch::Tensor desc = desc0.clone().requires_grad_();
    const std::vector<torch::Tensor> images = desc.unbind(0);
    const std::vector<torch::Tensor> kit_images(images.begin() + 1, images.end());
    torch::Tensor loss = torch::zeros({});
    for (const PlacementScores& s : PlacementScoresOf(images[0], pixels, torch::stack(kit_images), 20, 4)) loss = loss + s.mean_sq.mean();
    loss.backward();
  }
  state.SetLabel(fmt::format("S {} anchors {}", S, anchors));
}

// {profile, channels_last, batch}
BENCHMARK(BM_NetMapTrainStep)->Args({0, 1, 4})->Args({0, 0, 4})->Args({0, 1, 1})->Args({1, 1, 1})->Unit(benchmark::kMillisecond)->UseRealTime();
BENCHMARK(BM_NetMatchingTrainStep)->Args({0, 1, 20})->Args({0, 0, 20})->Args({0, 1, 5})->Unit(benchmark::kMillisecond)->UseRealTime();
BENCHMARK(BM_PlacementScoresPair)->Args({94, 2})->Args({124, 2})->Args({124, 1})->Unit(benchmark::kMillisecond)->UseRealTime();
BENCHMARK(BM_NetPlanForward)->Args({0, 1, 0})->Args({0, 0, 0})->Args({1, 1, 0})->Unit(benchmark::kMillisecond)->UseRealTime();

}  // namespace
}  // namespace form2fit::nn
