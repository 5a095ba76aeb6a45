#pragma once
/// The networks of Form2Fit (paper, Sec. "Method Overview" to "Matching Module") in libtorch: one
/// fully convolutional residual backbone, used with one output channel for the suction and place
/// maps and with d channels as the Siamese matching network (its two streams share these weights),
/// plus the conversions between heightmap inputs and tensors and the rotation of the kit stream.
/// This header includes libtorch; only nn/*.cc and its tests include it (compile time).

#include <filesystem>
#include <string>
#include <vector>

#include <Eigen/Core>
#include <opencv2/core.hpp>
#include <torch/torch.h>

#include "form2fit/nn/inputs.h"
#include "form2fit/nn/options.h"

namespace form2fit::nn {

/// Sums tensors over the ranks of a data-parallel run (nn/process_group.h RankGroup), for batch
/// normalisation with statistics of the whole global batch.
struct BatchStatsReducer {
  virtual ~BatchStatsReducer() = default;
  /// Element-wise sum over the ranks, in place (contiguous, on the CPU).
  virtual void SumInPlace(torch::Tensor& t) = 0;
};

/// Batch normalisation in training mode with the mean and variance of the whole global batch:
/// each rank's per-channel mean and variance are combined over the ranks by `reducer` (in
/// double), and the backward pass sums its two per-channel reductions over the ranks likewise, so
/// that every rank normalises with, and back-propagates through, the statistics one process would
/// have for the concatenated batch. `bn`'s running statistics are updated as BatchNorm2d updates them (the
/// unbiased variance, its momentum), identically on every rank. x: [N, C, H, W].
torch::Tensor SyncBatchNorm(torch::nn::BatchNorm2d& bn, const torch::Tensor& x, BatchStatsReducer& reducer);

/// Two 3x3 conv + BN (ReLU between and after the sum), with a 1x1 conv + BN projection shortcut
/// when the widths differ.
struct ResidualBlockImpl : torch::nn::Module {
  ResidualBlockImpl(int in_channels, int out_channels, int dilation);
  torch::Tensor forward(const torch::Tensor& x);
  torch::nn::Conv2d conv1{nullptr}, conv2{nullptr}, project{nullptr};
  torch::nn::BatchNorm2d bn1{nullptr}, bn2{nullptr}, project_bn{nullptr};
  BatchStatsReducer* sync = nullptr;  ///< non-null: SyncBatchNorm in training mode (SynchroniseBatchNorm).
  torch::Tensor Norm(torch::nn::BatchNorm2d& bn, const torch::Tensor& x);
};
TORCH_MODULE(ResidualBlock);

/// The backbone of the original implementation: conv3x3 + BN + ReLU to c, max-pool /2, residual
/// block to 2c, max-pool /2, residual blocks 4c-8c-4c-2c (the middle three dilated), bilinear x2,
/// residual block to c, bilinear x2, 1x1 conv to the outputs. Any input size (the upsamplings go
/// back to the sizes before each pooling), so the output has one value per input pixel. With
/// NetworkOptions::skip_connections, 1x1 convolutions of the stem's output (full resolution) and of
/// down1's (half) are added to the upsampled features before up1 and before the head. With
/// NetworkOptions::fine_input (`fine_stem`), the input is at `fine` = downsample times the network's
/// resolution: its `fine` x `fine` means and kFineChannels learned channels (fine_stem, stride
/// `fine`, ReLU) go into the stem, whose weights on the learned ones start at zero.
struct FcnImpl : torch::nn::Module {
  FcnImpl(int in_channels, int out_channels, const NetworkOptions& options);
  /// x: [B, in, H, W] normalised input -> [B, out, H, W]; with a fine stem x is
  /// [B, in, fine H, fine W].
  torch::Tensor forward(const torch::Tensor& x);
  torch::nn::Conv2d stem{nullptr}, head{nullptr}, skip_full{nullptr}, skip_half{nullptr}, fine_stem{nullptr};
  int fine = 1;  ///< input cells per network pixel along each axis (1: no fine stem).
  torch::nn::BatchNorm2d stem_bn{nullptr};
  ResidualBlock down1{nullptr}, mid1{nullptr}, mid2{nullptr}, mid3{nullptr}, mid4{nullptr}, up1{nullptr};
  bool channels_last = true;
  BatchStatsReducer* sync = nullptr;  ///< as ResidualBlockImpl::sync
};
TORCH_MODULE(Fcn);

/// Every batch normalisation of `net` (the stem's and the blocks') uses SyncBatchNorm with
/// `reducer` in training mode from now on; nullptr: the ordinary per-process BatchNorm2d again.
/// Inference (eval mode) uses the running statistics either way.
void SynchroniseBatchNorm(Fcn& net, BatchStatsReducer* reducer);

/// Number of input channels: gray and height.
inline constexpr int kInputChannels = 2;
/// Learned detail channels of a fine stem (NetworkOptions::fine_input).
inline constexpr int kFineChannels = 6;

/// A suction or place network (one logit per pixel).
Fcn MakeMapNetwork(const NetworkOptions& options);
/// The Siamese matching network (descriptor_dim channels per pixel).
Fcn MakeMatchingNetwork(const NetworkOptions& options);
/// Puts every 4-D parameter and buffer into channels-last layout when the options ask for it
/// (after construction, loading or moving to a device).
void ApplyMemoryFormat(Fcn& net);
int64_t ParameterCount(torch::nn::Module& module);

/// Network inputs (CV_32FC2: gray in [0, 1], height in metres; see inputs.h) as a raw
/// [B, 2, H, W] float tensor, not yet normalised. @throws InputError on mixed sizes or types.
torch::Tensor InputTensor(const std::vector<cv::Mat>& inputs);
/// (x - mean) / std per channel, in the layout the options ask for.
torch::Tensor Normalise(const torch::Tensor& raw, const Normalisation& n, bool channels_last);

/// The kit stream's rotation: image `b` of the raw batch turned by angles[b] (radians,
/// counter-clockwise in (x = col, y = row), as the suction tool's theta) about the image centre
/// (rows / 2, cols / 2) in continuous (row, col); bilinear, zero (the table) outside. Rotate raw
/// inputs, before Normalise, so that the fill is the table's height.
torch::Tensor RotateImages(const torch::Tensor& raw, const std::vector<double>& angles);
/// (RotatePoint, in inputs.h, says where RotateImages moves a point.)

}  // namespace form2fit::nn

namespace form2fit::nn {

/// The three networks by name: "suction", "place" (map networks), "matching".
Fcn MakeNetwork(const std::string& name, const NetworkOptions& options);
/// Writes the weights atomically (common/json.h WriteFileAtomic: a full disk is a WriteError
/// naming the file, nothing half-written is left). The archive is made in memory first: libtorch's
/// file writer aborts the process from a destructor when a write fails.
void SaveNetwork(Fcn& net, const std::filesystem::path& path);
/// The optimiser's state, likewise (training checkpoints).
void SaveOptimizer(torch::optim::Optimizer& optimizer, const std::filesystem::path& path);
/// The first line of a libtorch error (without its backtrace), printable: for "FILE: cannot read
/// ...: LINE" messages.
std::string TorchErrorLine(const std::exception& e);
/// Reads weights saved by SaveNetwork into `net` (whose options must match).
/// @throws InputError "PATH: cannot read network weights: ..." on a missing, corrupt or
/// mismatched file.
void LoadNetwork(Fcn& net, const std::filesystem::path& path);
/// Loads the weights at `path`, saved by a network of options `from`, into `net`, which may have
/// grown from those options: every parameter and buffer of the saved network is copied by name;
/// those `net` has in addition (the skip connections, a fine stem) keep their construction, and a
/// stem that grew input channels gets the saved weights on the first ones and zero on the others,
/// so that `net` computes what the saved network did (with a fine stem: on the input's means).
/// @throws InputError as LoadNetwork, or naming the option when `net` is not a growth of `from`
/// (CanGrow).
void GrowFrom(Fcn& net, const NetworkOptions& net_options, const std::filesystem::path& path, const NetworkOptions& from);
/// Whether a network of options `to` can start from one of `from` (GrowFrom): equal options, or
/// equal but for skip connections or fine inputs added. On false, `why` names the difference.
bool CanGrow(const NetworkOptions& from, const NetworkOptions& to, std::string* why = nullptr);

}  // namespace form2fit::nn
