#pragma once
/// The collectives of a data-parallel run on libtorch's own c10d (ProcessGroupGloo over a
/// TCPStore rendezvous, the backend torch.distributed uses on CPU), and the gradient buckets the
/// trainer all-reduces after every backward pass (the C++ API has no DistributedDataParallel).
/// libtorch in this header: nn's own, not installed.

#include <chrono>
#include <cstdint>
#include <memory>
#include <vector>

#include <torch/torch.h>

#include "form2fit/nn/networks.h"
#include "form2fit/nn/ranks.h"

namespace form2fit::nn {

/// A collective failed: a rank died (its connections closed) or did not answer within the
/// timeout. The message names this rank and what it waited for.
class RankFailure : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

/// The processes of one run. Every rank constructs one with the same world size and master
/// address; rank 0 serves the store. Every collective is blocking and bounded by `timeout`: a
/// peer that dies or hangs makes it throw RankFailure instead of waiting for ever.
class RankGroup : public BatchStatsReducer {
 public:
  /// @throws RankFailure when the other ranks do not join within `timeout`, or rank 0's port is
  /// taken.
  RankGroup(const RankEnv& env, std::chrono::milliseconds timeout);
  ~RankGroup() override;
  RankGroup(const RankGroup&) = delete;
  RankGroup& operator=(const RankGroup&) = delete;

  int rank() const { return env_.rank; }
  int size() const { return env_.world_size; }
  std::chrono::milliseconds timeout() const { return timeout_; }

  /// Element-wise sum (or maximum) over the ranks, in place; `t` the same shape and type on every
  /// rank (Gloo reduces on the CPU: a tensor elsewhere, or not contiguous, goes through a copy).
  void SumInPlace(torch::Tensor& t) override;
  void MaxInPlace(torch::Tensor& t);
  /// Rank `root`'s values into `t` on every rank.
  void BroadcastInPlace(torch::Tensor& t, int root = 0);
  /// One value's sum over the ranks (a count, a flag).
  double Sum(double value);
  /// Waits until every rank arrives.
  void Barrier();

  /// Wall time spent in collectives and bytes passed to them since construction (this rank).
  double seconds() const { return seconds_; }
  int64_t bytes() const { return bytes_; }

 private:
  struct Impl;
  template <typename F>
  void Run(const char* what, torch::Tensor& t, F&& collective);
  RankEnv env_;
  std::chrono::milliseconds timeout_;
  std::unique_ptr<Impl> impl_;
  double seconds_ = 0;
  int64_t bytes_ = 0;
};

/// The gradients of a network's parameters packed, in parameter order, into flat float buffers of
/// at most `bucket_bytes` each (a parameter larger than that gets a bucket of its own), so that a
/// step all-reduces a few buffers instead of one tensor per parameter.
class GradientBuckets {
 public:
  GradientBuckets(std::vector<torch::Tensor> parameters, int64_t bucket_bytes);
  int size() const { return static_cast<int>(first_.size()); }
  /// The parameter indices [first, last) of bucket `i`.
  std::pair<int, int> Range(int i) const;
  /// Bucket `i`'s gradients as one 1-D float tensor on the CPU (a parameter without a gradient as
  /// zeros).
  torch::Tensor Pack(int i) const;
  /// `flat` (Pack's layout) back into the gradients of bucket `i`'s parameters, each keeping its
  /// shape and memory format. @throws InputError on a size that is not the bucket's.
  void Unpack(int i, const torch::Tensor& flat);
  /// Sums every gradient over the ranks of `group` (in place).
  void AllReduce(RankGroup& group);

 private:
  std::vector<torch::Tensor> parameters_;
  std::vector<int> first_;  // bucket i holds parameters [first_[i], first_[i + 1])
  std::vector<int64_t> elements_;  // per bucket
};

/// Rank 0's parameters and buffers (batch-norm statistics) copied into every rank's `module`.
void BroadcastModule(torch::nn::Module& module, RankGroup& group);

}  // namespace form2fit::nn
