#include "form2fit/nn/process_group.h"

#include <exception>
#include <map>
#include <thread>

#include <gtest/gtest.h>

#include "form2fit/common/error.h"
#include "form2fit/nn/networks.h"
#include "form2fit/nn/ranks.h"
#include "form2fit/perception/test/test_util.h"

namespace form2fit::nn {
namespace {

using perception::testing::MessageOf;
using namespace std::chrono_literals;

/// Runs fn(rank, group) on `n` threads, each one rank of a run on loopback (127.0.0.1 only), and
/// rethrows the first rank's exception.
template <typename F>
void OnLoopbackRanks(int n, F fn, std::chrono::milliseconds timeout = 30s) {
  const int port = FreeLoopbackPort();
  std::vector<std::exception_ptr> errors(n);
  std::vector<std::thread> threads;
  for (int r = 0; r < n; ++r)
    threads.emplace_back([&, r] {
      try {
        RankEnv env;
        env.rank = r;
        env.world_size = n;
        env.local_rank = r;
        env.master_port = port;
        RankGroup group(env, timeout);
        fn(r, group);
      } catch (...) {
        errors[r] = std::current_exception();
      }
    });
  for (auto& t : threads) t.join();
  for (auto& e : errors)
    if (e) std::rethrow_exception(e);
}

RankEnv EnvOf(const std::map<std::string, std::string>& vars) {
  return RankEnvFrom([&](const char* name) {
    const auto it = vars.find(name);
    return it == vars.end() ? std::string() : it->second;
  });
}

TEST(RankEnv, ReadsTorchrunsVariablesAndIsOneProcessWithoutThem) {
  const RankEnv none = EnvOf({});
  EXPECT_FALSE(none.distributed());
  EXPECT_EQ(none.rank, 0);
  EXPECT_EQ(none.world_size, 1);
  const RankEnv env = EnvOf({{"RANK", "3"}, {"WORLD_SIZE", "8"}, {"LOCAL_RANK", "1"}, {"MASTER_ADDR", "10.0.0.2"}, {"MASTER_PORT", "29400"}});
  EXPECT_TRUE(env.distributed());
  EXPECT_EQ(env.rank, 3);
  EXPECT_EQ(env.world_size, 8);
  EXPECT_EQ(env.local_rank, 1);
  EXPECT_EQ(env.master_addr, "10.0.0.2");
  EXPECT_EQ(env.master_port, 29400);
  EXPECT_FALSE(EnvOf({{"RANK", "0"}, {"WORLD_SIZE", "1"}}).distributed());  // torchrun --nproc_per_node=1
}

TEST(RankEnv, BadValuesNameTheVariable) {
  auto message = [](const std::map<std::string, std::string>& vars) { return MessageOf([&] { EnvOf(vars); }); };
  EXPECT_EQ(message({{"RANK", "0"}, {"WORLD_SIZE", "two"}, {"MASTER_PORT", "1"}}), "WORLD_SIZE: must be an integer >= 1, got \"two\"");
  EXPECT_EQ(message({{"RANK", "2"}, {"WORLD_SIZE", "2"}, {"MASTER_PORT", "1"}}), "RANK: 2 is not below WORLD_SIZE 2");
  EXPECT_EQ(message({{"RANK", "-1"}, {"WORLD_SIZE", "2"}, {"MASTER_PORT", "1"}}), "RANK: must be an integer >= 0, got \"-1\"");
  EXPECT_NE(message({{"RANK", "0"}}).find("WORLD_SIZE is not"), std::string::npos);
  EXPECT_NE(message({{"WORLD_SIZE", "2"}}).find("RANK is not"), std::string::npos);
  EXPECT_EQ(message({{"RANK", "0"}, {"WORLD_SIZE", "2"}, {"MASTER_PORT", "0"}}), "MASTER_PORT: must be 1 to 65535, got \"0\"");
  EXPECT_NE(message({{"RANK", "0"}, {"WORLD_SIZE", "2"}}).find("MASTER_PORT: not set"), std::string::npos);
}

TEST(GradientBuckets, SplitInParameterOrderAndRestoreEveryGradientExactly) {
  torch::manual_seed(3);
  // 10 + 300 floats fit 1250 bytes (the next 5 would not), 5 + 48 too, the 1000 alone exceed it.
  std::vector<torch::Tensor> params = {torch::randn({10}), torch::randn({300}), torch::randn({5}), torch::randn({2, 3, 2, 4}),
                                       torch::randn({10, 4, 5, 5}).contiguous(at::MemoryFormat::ChannelsLast), torch::randn({64})};
  for (auto& p : params) p.set_requires_grad(true);
  for (size_t i = 0; i + 1 < params.size(); ++i) params[i].mutable_grad() = torch::randn_like(params[i]);  // the last has none
  GradientBuckets buckets(params, 1250);
  ASSERT_EQ(buckets.size(), 4);
  EXPECT_EQ(buckets.Range(0), std::make_pair(0, 2));
  EXPECT_EQ(buckets.Range(1), std::make_pair(2, 4));
  EXPECT_EQ(buckets.Range(2), std::make_pair(4, 5));  // larger than a bucket: one of its own
  EXPECT_EQ(buckets.Range(3), std::make_pair(5, 6));
  std::vector<torch::Tensor> before;
  for (auto& p : params) before.push_back(p.grad().defined() ? p.grad().clone() : torch::Tensor());
  std::vector<torch::Tensor> packed;
  for (int i = 0; i < buckets.size(); ++i) packed.push_back(buckets.Pack(i));
  EXPECT_EQ(packed[0].numel(), 310);
  EXPECT_TRUE(torch::equal(packed[0].slice(0, 10, 310), params[1].grad()));
  EXPECT_TRUE(torch::equal(packed[3], torch::zeros({64})));  // no gradient reads as zeros
  for (auto& p : params)
    if (p.grad().defined()) p.mutable_grad().zero_();
  for (int i = 0; i < buckets.size(); ++i) buckets.Unpack(i, packed[i]);
  for (size_t i = 0; i + 1 < params.size(); ++i) EXPECT_TRUE(torch::equal(params[i].grad(), before[i])) << "parameter " << i;
  EXPECT_TRUE(params[4].grad().is_contiguous(at::MemoryFormat::ChannelsLast));
  EXPECT_TRUE(torch::equal(params[5].grad(), torch::zeros({64})));
  EXPECT_NE(MessageOf([&] { buckets.Unpack(0, torch::zeros({309})); }).find("holds 310 values"), std::string::npos);
}

TEST(RankGroup, SumsTakesTheMaximumAndBroadcastsOverLoopbackRanks) {
  OnLoopbackRanks(3, [](int r, RankGroup& g) {
    EXPECT_EQ(g.rank(), r);
    EXPECT_EQ(g.size(), 3);
    torch::Tensor t = torch::tensor({1.0f * r, 2.0f});
    g.SumInPlace(t);
    EXPECT_TRUE(torch::equal(t, torch::tensor({3.0f, 6.0f})));
    torch::Tensor m = torch::tensor({static_cast<int64_t>(10 - r)});
    g.MaxInPlace(m);
    EXPECT_EQ(m.item<int64_t>(), 10);
    torch::Tensor b = torch::full({4}, static_cast<double>(r + 5), torch::kFloat64);
    g.BroadcastInPlace(b, 0);
    EXPECT_TRUE(torch::equal(b, torch::full({4}, 5.0, torch::kFloat64)));
    EXPECT_DOUBLE_EQ(g.Sum(0.5), 1.5);
    EXPECT_GT(g.bytes(), 0);
  });
}

TEST(RankGroup, AnUnansweredCollectiveFailsNamingTheRank) {
  // Rank 1 joins and then never calls the collective rank 0 waits in: rank 0 gets RankFailure
  // once the timeout passes, not a hang.
  OnLoopbackRanks(
      2,
      [](int r, RankGroup& g) {
        if (r == 1) {
          std::this_thread::sleep_for(8s);
          return;
        }
        torch::Tensor t = torch::ones({1});
        std::string m = "no RankFailure";
        try {
          g.SumInPlace(t);
        } catch (const RankFailure& e) {
          m = e.what();
        }
        EXPECT_NE(m.find("rank 0 of 2: all-reduce (sum) failed"), std::string::npos) << m;
        EXPECT_NE(m.find("did not answer within 3 s"), std::string::npos) << m;
      },
      3s);
}

/// A's and B's relative difference ||a - b|| / ||a||.
double RelativeDifference(const torch::Tensor& a, const torch::Tensor& b) {
  return ((a - b).norm() / a.norm().clamp_min(1e-30)).item<double>();
}

TEST(SyncBatchNorm, OverTwoRanksEqualsBatchNormOfTheWholeBatch) {
  torch::manual_seed(5);
  const torch::Tensor x = torch::randn({4, 3, 5, 6}) * 2 + 1, w_out = torch::randn({4, 3, 5, 6});
  const torch::Tensor weight = torch::rand({3}) + 0.5, bias = torch::randn({3});
  auto make_bn = [&] {
    torch::nn::BatchNorm2d bn(3);
    torch::NoGradGuard no_grad;
    bn->weight.copy_(weight);
    bn->bias.copy_(bias);
    return bn;
  };
  // One process, the whole batch.
  torch::nn::BatchNorm2d ref = make_bn();
  const torch::Tensor xr = x.clone().set_requires_grad(true);
  const torch::Tensor yr = ref(xr);
  (yr * w_out).sum().backward();
  // Two ranks, two images each.
  std::vector<torch::nn::BatchNorm2d> bns = {make_bn(), make_bn()};
  std::vector<torch::Tensor> xs(2), ys(2);
  OnLoopbackRanks(2, [&](int r, RankGroup& g) {
    xs[r] = x.slice(0, 2 * r, 2 * r + 2).clone().set_requires_grad(true);
    ys[r] = SyncBatchNorm(bns[r], xs[r], g);
    (ys[r] * w_out.slice(0, 2 * r, 2 * r + 2)).sum().backward();
    for (auto* t : {&bns[r]->weight, &bns[r]->bias}) g.SumInPlace(t->mutable_grad());  // what the gradient buckets do
  });
  EXPECT_LT(RelativeDifference(yr, torch::cat({ys[0], ys[1]})), 1e-6);
  EXPECT_LT(RelativeDifference(xr.grad(), torch::cat({xs[0].grad(), xs[1].grad()})), 1e-5);
  for (int r = 0; r < 2; ++r) {
    EXPECT_LT(RelativeDifference(ref->weight.grad(), bns[r]->weight.grad()), 1e-5);
    EXPECT_LT(RelativeDifference(ref->bias.grad(), bns[r]->bias.grad()), 1e-5);
    EXPECT_LT(RelativeDifference(ref->running_mean, bns[r]->running_mean), 1e-6);
    EXPECT_LT(RelativeDifference(ref->running_var, bns[r]->running_var), 1e-6);
    EXPECT_EQ(bns[r]->num_batches_tracked.item<int64_t>(), 1);
  }
}

TEST(DataParallel, TwoRanksGetTheGradientsOfOneProcessOnTheWholeBatch) {
  // The trainer's recipe on a small backbone: batch statistics synchronised, each rank's loss
  // share its sum over the global batch's count, gradients summed in buckets.
  NetworkOptions o = ProfileNetworkOptions("cpu");
  o.base_channels = 4;
  std::vector<Fcn> nets;
  for (int i = 0; i < 3; ++i) {
    torch::manual_seed(7);  // the same initial weights
    nets.push_back(MakeMapNetwork(o));
  }
  torch::manual_seed(8);
  const torch::Tensor x = torch::randn({4, kInputChannels, 20, 24}).contiguous(at::MemoryFormat::ChannelsLast);
  const torch::Tensor target = torch::randn({4, 1, 20, 24});
  auto loss_sum = [&](Fcn& net, const torch::Tensor& in, const torch::Tensor& t) { return (net(in) - t).pow(2).sum(); };
  const double count = static_cast<double>(target.numel());
  (loss_sum(nets[0], x, target) / count).backward();
  OnLoopbackRanks(2, [&](int r, RankGroup& g) {
    Fcn& net = nets[1 + r];
    SynchroniseBatchNorm(net, &g);
    (loss_sum(net, x.slice(0, 2 * r, 2 * r + 2), target.slice(0, 2 * r, 2 * r + 2)) / count).backward();
    GradientBuckets buckets(net->parameters(), 16 << 10);  // several buckets
    EXPECT_GT(buckets.size(), 3);
    buckets.AllReduce(g);
  });
  const auto ref = nets[0]->named_parameters();
  for (int r = 0; r < 2; ++r) {
    const auto got = nets[1 + r]->named_parameters();
    std::vector<torch::Tensor> a, b;
    for (const auto& item : ref) {
      a.push_back(item.value().grad().reshape({-1}));
      b.push_back(got[item.key()].grad().reshape({-1}));
      EXPECT_LT(RelativeDifference(a.back(), b.back()), 1e-4) << item.key();
    }
    EXPECT_LT(RelativeDifference(torch::cat(a), torch::cat(b)), 1e-5) << "rank " << r;
  }
  // Batch statistics: the same running means on every rank and in the one process.
  EXPECT_LT(RelativeDifference(nets[0]->stem_bn->running_mean, nets[1]->stem_bn->running_mean), 1e-5);
  EXPECT_TRUE(torch::equal(nets[1]->stem_bn->running_mean, nets[2]->stem_bn->running_mean));
}

}  // namespace
}  // namespace form2fit::nn
