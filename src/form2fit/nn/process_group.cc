#include "form2fit/nn/process_group.h"

#include <chrono>

#include <fmt/format.h>
#include <torch/csrc/distributed/c10d/ProcessGroupGloo.hpp>
#include <torch/csrc/distributed/c10d/TCPStore.hpp>

#include "form2fit/common/error.h"

namespace form2fit::nn {

struct RankGroup::Impl {
  c10::intrusive_ptr<c10d::Store> store;
  c10::intrusive_ptr<c10d::ProcessGroupGloo> group;
};

namespace {

using Clock = std::chrono::steady_clock;

std::string FirstLine(const std::exception& e) { return TorchErrorLine(e); }

}  // namespace

RankGroup::RankGroup(const RankEnv& env, std::chrono::milliseconds timeout) : env_(env), timeout_(timeout), impl_(std::make_unique<Impl>()) {
  if (env.world_size < 1 || env.rank < 0 || env.rank >= env.world_size)
    throw InputError(fmt::format("RANK: {} of WORLD_SIZE {} is no rank of the run", env.rank, env.world_size));
  try {
    c10d::TCPStoreOptions so;
    so.port = static_cast<std::uint16_t>(env.master_port);
    so.isServer = env.rank == 0;
    so.numWorkers = env.world_size;
    so.waitWorkers = true;
    so.timeout = timeout;
    impl_->store = c10::make_intrusive<c10d::TCPStore>(env.master_addr, so);
    auto options = c10d::ProcessGroupGloo::Options::create(timeout);
    // Gloo's own connections leave from the address that reaches the master: loopback for a
    // machine's own ranks, the host's interface towards another machine.
    options->devices.push_back(env.master_addr == "127.0.0.1" || env.master_addr == "localhost"
                                   ? c10d::ProcessGroupGloo::createDeviceForHostname("127.0.0.1")
                                   : c10d::ProcessGroupGloo::createDefaultDevice());
    options->threads = 1;
    impl_->group = c10::make_intrusive<c10d::ProcessGroupGloo>(impl_->store, env.rank, env.world_size, options);
  } catch (const std::exception& e) {
    throw RankFailure(fmt::format("rank {} of {}: cannot join the run at {}:{} within {} s: {}", env.rank, env.world_size, env.master_addr,
                                  env.master_port, timeout.count() / 1000.0, FirstLine(e)));
  }
}

RankGroup::~RankGroup() = default;

template <typename F>
void RankGroup::Run(const char* what, torch::Tensor& t, F&& collective) {
  // Gloo reduces contiguous CPU tensors: others (a CUDA build's) go through a CPU copy.
  const bool staged = !t.device().is_cpu() || !t.is_contiguous();
  torch::Tensor buffer = staged ? t.to(torch::kCPU).contiguous() : t;
  const auto start = Clock::now();
  try {
    std::vector<at::Tensor> v = {buffer};
    collective(v)->wait(timeout_);
  } catch (const std::exception& e) {
    throw RankFailure(fmt::format("rank {} of {}: {} failed (another rank died or did not answer within {} s): {}", env_.rank, env_.world_size,
                                  what, timeout_.count() / 1000.0, FirstLine(e)));
  }
  if (staged) t.copy_(buffer);
  seconds_ += std::chrono::duration<double>(Clock::now() - start).count();
  bytes_ += static_cast<int64_t>(t.numel() * t.element_size());
}

void RankGroup::SumInPlace(torch::Tensor& t) {
  if (size() == 1) return;
  Run("all-reduce (sum)", t, [&](std::vector<at::Tensor>& v) { return impl_->group->allreduce(v); });
}

void RankGroup::MaxInPlace(torch::Tensor& t) {
  if (size() == 1) return;
  c10d::AllreduceOptions o;
  o.reduceOp = c10d::ReduceOp::MAX;
  Run("all-reduce (max)", t, [&](std::vector<at::Tensor>& v) { return impl_->group->allreduce(v, o); });
}

void RankGroup::BroadcastInPlace(torch::Tensor& t, int root) {
  if (size() == 1) return;
  c10d::BroadcastOptions o;
  o.rootRank = root;
  Run("broadcast", t, [&](std::vector<at::Tensor>& v) { return impl_->group->broadcast(v, o); });
}

double RankGroup::Sum(double value) {
  torch::Tensor t = torch::tensor({value}, torch::kFloat64);
  SumInPlace(t);
  return t.item<double>();
}

void RankGroup::Barrier() {
  torch::Tensor t = torch::zeros({1}, torch::kFloat64);
  SumInPlace(t);
}

GradientBuckets::GradientBuckets(std::vector<torch::Tensor> parameters, int64_t bucket_bytes) : parameters_(std::move(parameters)) {
  if (bucket_bytes < 1) throw InputError(fmt::format("GradientBuckets: bucket size must be positive, got {}", bucket_bytes));
  int64_t in_bucket = 0;
  for (int i = 0; i < static_cast<int>(parameters_.size()); ++i) {
    const int64_t bytes = parameters_[i].numel() * static_cast<int64_t>(sizeof(float));
    if (first_.empty() || (in_bucket > 0 && in_bucket + bytes > bucket_bytes)) {
      first_.push_back(i);
      elements_.push_back(0);
      in_bucket = 0;
    }
    in_bucket += bytes;
    elements_.back() += parameters_[i].numel();
  }
}

std::pair<int, int> GradientBuckets::Range(int i) const {
  return {first_.at(i), i + 1 < size() ? first_[i + 1] : static_cast<int>(parameters_.size())};
}

torch::Tensor GradientBuckets::Pack(int i) const {
  const auto [a, b] = Range(i);
  std::vector<torch::Tensor> parts;
  for (int p = a; p < b; ++p) {
    const torch::Tensor& g = parameters_[p].grad();
    // reshape follows the logical (row-major) order whatever the memory format.
    parts.push_back(g.defined() ? g.to(torch::kCPU, torch::kFloat32).reshape({-1}) : torch::zeros({parameters_[p].numel()}, torch::kFloat32));
  }
  return torch::cat(parts).contiguous();
}

void GradientBuckets::Unpack(int i, const torch::Tensor& flat) {
  if (flat.dim() != 1 || flat.numel() != elements_.at(i))
    throw InputError(fmt::format("GradientBuckets::Unpack: bucket {} holds {} values, got {}", i, elements_[i], flat.numel()));
  const auto [a, b] = Range(i);
  int64_t offset = 0;
  for (int p = a; p < b; ++p) {
    torch::Tensor& param = parameters_[p];
    const int64_t n = param.numel();
    const torch::Tensor part = flat.slice(0, offset, offset + n).view(param.sizes());
    torch::NoGradGuard no_grad;
    if (!param.grad().defined()) param.mutable_grad() = torch::zeros_like(param);
    param.mutable_grad().copy_(part);  // by logical index: the gradient keeps its memory format
    offset += n;
  }
}

void GradientBuckets::AllReduce(RankGroup& group) {
  for (int i = 0; i < size(); ++i) {
    torch::Tensor flat = Pack(i);
    group.SumInPlace(flat);
    Unpack(i, flat);
  }
}

void BroadcastModule(torch::nn::Module& module, RankGroup& group) {
  torch::NoGradGuard no_grad;
  auto broadcast = [&](torch::Tensor& t) {
    torch::Tensor c = t.contiguous().clone();
    group.BroadcastInPlace(c, 0);
    t.copy_(c);
  };
  for (auto& p : module.parameters()) broadcast(p);
  for (auto& b : module.buffers()) broadcast(b);
}

}  // namespace form2fit::nn
