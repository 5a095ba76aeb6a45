#include "form2fit/nn/networks.h"

#include <cmath>
#include <sstream>

#include <fmt/format.h>
#include <fmt/ranges.h>

#include "form2fit/common/error.h"
#include "form2fit/common/json.h"
#include "form2fit/common/strings.h"
#include "form2fit/nn/torch_archive.h"

namespace form2fit::nn {

namespace {

torch::nn::Conv2d Conv3x3(int in, int out, int dilation) {
  return torch::nn::Conv2d(torch::nn::Conv2dOptions(in, out, 3).padding(dilation).dilation(dilation).bias(false));
}

/// Back to the size before a 2 x 2 max-pooling of ceil mode: twice the size, bilinear, then cut
/// to h x w. Pooled pixel i covers pixels 2i and 2i + 1, so doubling is where every feature
/// belongs; when h or w was odd the pooling added a half-empty last pixel, whose second half is
/// cut off (interpolating to h x w instead would stretch the features by 2 x ceil(h / 2) / h,
/// shifting them by up to a pooled pixel across the image).
torch::Tensor UpsampleTo(const torch::Tensor& x, int64_t h, int64_t w) {
  namespace F = torch::nn::functional;
  const torch::Tensor up =
      F::interpolate(x, F::InterpolateFuncOptions().scale_factor(std::vector<double>{2.0, 2.0}).mode(torch::kBilinear).align_corners(false));
  return up.size(2) == h && up.size(3) == w ? up : up.narrow(2, 0, h).narrow(3, 0, w);
}

}  // namespace

ResidualBlockImpl::ResidualBlockImpl(int in_channels, int out_channels, int dilation) {
  conv1 = register_module("conv1", Conv3x3(in_channels, out_channels, dilation));
  bn1 = register_module("bn1", torch::nn::BatchNorm2d(out_channels));
  conv2 = register_module("conv2", Conv3x3(out_channels, out_channels, dilation));
  bn2 = register_module("bn2", torch::nn::BatchNorm2d(out_channels));
  if (in_channels != out_channels) {
    project = register_module("project", torch::nn::Conv2d(torch::nn::Conv2dOptions(in_channels, out_channels, 1).bias(false)));
    project_bn = register_module("project_bn", torch::nn::BatchNorm2d(out_channels));
  }
}

torch::Tensor ResidualBlockImpl::Norm(torch::nn::BatchNorm2d& bn, const torch::Tensor& x) {
  return sync && is_training() ? SyncBatchNorm(bn, x, *sync) : bn(x);
}

torch::Tensor ResidualBlockImpl::forward(const torch::Tensor& x) {
  torch::Tensor y = torch::relu(Norm(bn1, conv1(x)));
  y = Norm(bn2, conv2(y));
  const torch::Tensor shortcut = project ? Norm(project_bn, project(x)) : x;
  return torch::relu(y + shortcut);
}

FcnImpl::FcnImpl(int in_channels, int out_channels, const NetworkOptions& o) : channels_last(o.channels_last) {
  const int c = o.base_channels, d = o.dilation;
  if (o.fine_input) {
    if (o.downsample < 2 || o.downsample % 2 != 0)
      throw InputError(fmt::format("network options: fine_input needs an even downsample, not {}", o.downsample));
    fine = o.downsample;
    // Output pixel i sees input cells [fine i - fine / 2, fine i + 3 fine / 2): centred on the
    // fine x fine block it stands for, as the means are.
    fine_stem = register_module(
        "fine_stem", torch::nn::Conv2d(torch::nn::Conv2dOptions(in_channels, kFineChannels, 2 * fine).stride(fine).padding(fine / 2)));
  }
  stem = register_module("stem", Conv3x3(fine_stem ? in_channels + kFineChannels : in_channels, c, 1));
  if (fine_stem) {
    torch::NoGradGuard no_grad;
    stem->weight.narrow(1, in_channels, kFineChannels).zero_();
  }
  stem_bn = register_module("stem_bn", torch::nn::BatchNorm2d(c));
  down1 = register_module("down1", ResidualBlock(c, 2 * c, 1));
  mid1 = register_module("mid1", ResidualBlock(2 * c, 4 * c, d));
  mid2 = register_module("mid2", ResidualBlock(4 * c, 8 * c, d));
  mid3 = register_module("mid3", ResidualBlock(8 * c, 4 * c, d));
  mid4 = register_module("mid4", ResidualBlock(4 * c, 2 * c, 1));
  up1 = register_module("up1", ResidualBlock(2 * c, c, 1));
  head = register_module("head", torch::nn::Conv2d(torch::nn::Conv2dOptions(c, out_channels, 1)));
  if (o.skip_connections) {
    skip_full = register_module("skip_full", torch::nn::Conv2d(torch::nn::Conv2dOptions(c, c, 1).bias(false)));
    skip_half = register_module("skip_half", torch::nn::Conv2d(torch::nn::Conv2dOptions(2 * c, 2 * c, 1).bias(false)));
    torch::NoGradGuard no_grad;
    skip_full->weight.zero_();
    skip_half->weight.zero_();
  }
}

torch::Tensor FcnImpl::forward(const torch::Tensor& input) {
  const torch::Tensor x = fine_stem ? torch::cat({torch::avg_pool2d(input, fine), torch::relu(fine_stem(input))}, 1) : input;
  const int64_t h0 = x.size(2), w0 = x.size(3);
  const torch::Tensor full = torch::relu(sync && is_training() ? SyncBatchNorm(stem_bn, stem(x), *sync) : stem_bn(stem(x)));
  torch::Tensor y = torch::max_pool2d(full, 2, 2, 0, 1, /*ceil_mode=*/true);
  const int64_t h1 = y.size(2), w1 = y.size(3);
  const torch::Tensor half = down1(y);
  y = torch::max_pool2d(half, 2, 2, 0, 1, /*ceil_mode=*/true);
  y = UpsampleTo(mid4(mid3(mid2(mid1(y)))), h1, w1);
  if (skip_half) y = y + skip_half(half);
  y = UpsampleTo(up1(y), h0, w0);
  if (skip_full) y = y + skip_full(full);
  return head(y);
}

namespace {

/// Batch normalisation with statistics summed over the ranks, as an autograd function: the
/// forward pass normalises with libtorch's own kernel (eval-mode batch_norm on the global mean
/// and variance), the backward pass sums the two per-channel reductions it needs over the ranks.
/// Each rank's mean and variance (var_mean, accurate to about 1e-7 on the cpu profile's large
/// padded canvases) are combined over the ranks in double.
struct SyncBatchNormFunction : torch::autograd::Function<SyncBatchNormFunction> {
  static torch::Tensor forward(torch::autograd::AutogradContext* ctx, const torch::Tensor& x, const torch::Tensor& weight,
                               const torch::Tensor& bias, torch::nn::BatchNorm2dImpl* bn, BatchStatsReducer* reducer) {
    const int64_t C = x.size(1);
    const double n_local = static_cast<double>(x.numel() / C);
    const auto [var_f32, mean_f32] = torch::var_mean(x, {0, 2, 3}, /*unbiased=*/false);
    const torch::Tensor var_l = var_f32.to(torch::kFloat64), mean_l = mean_f32.to(torch::kFloat64);
    // [n mean_c, n (var_c + mean_c^2), n]: the sums of x and x^2 and the count, one all-reduce.
    torch::Tensor stats = torch::cat({mean_l * n_local, (var_l + mean_l * mean_l) * n_local, torch::full({1}, n_local, mean_l.options())});
    reducer->SumInPlace(stats);
    const double n = stats[2 * C].item<double>();
    const torch::Tensor mean = stats.slice(0, 0, C) / n;
    const torch::Tensor var = (stats.slice(0, C, 2 * C) / n - mean * mean).clamp_min(0);
    const double eps = bn->options.eps();
    const torch::Tensor mean_f = mean.to(torch::kFloat32), var_f = var.to(torch::kFloat32);
    const torch::Tensor invstd = (var + eps).rsqrt().to(torch::kFloat32);
    {
      torch::NoGradGuard no_grad;
      const double momentum = bn->options.momentum().value_or(0.1);
      bn->running_mean.mul_(1 - momentum).add_(mean_f, momentum);
      bn->running_var.mul_(1 - momentum).add_((var * (n / std::max(1.0, n - 1))).to(torch::kFloat32), momentum);
      bn->num_batches_tracked.add_(1);
    }
    ctx->save_for_backward({x, weight, mean_f, invstd, var_f});
    ctx->saved_data["reducer"] = reinterpret_cast<int64_t>(reducer);
    ctx->saved_data["count"] = n;
    ctx->saved_data["eps"] = eps;
    return torch::batch_norm(x, weight, bias, mean_f, var_f, /*training=*/false, 0.0, eps, /*cudnn_enabled=*/false);
  }
  static torch::autograd::tensor_list backward(torch::autograd::AutogradContext* ctx, torch::autograd::tensor_list grads) {
    const auto saved = ctx->get_saved_variables();
    const torch::Tensor &x = saved[0], &weight = saved[1], &mean = saved[2], &invstd = saved[3], &var = saved[4];
    auto* reducer = reinterpret_cast<BatchStatsReducer*>(ctx->saved_data["reducer"].toInt());
    const double n = ctx->saved_data["count"].toDouble();
    const int64_t C = x.size(1);
    const torch::Tensor& dy = grads[0];
    // libtorch's eval-mode backward gives the direct term dy invstd w and, fused, this rank's
    // reductions: the bias's gradient sum dy and the weight's sum dy (x - mean) invstd.
    const auto [dx_direct, grad_weight, grad_bias] =
        torch::native_batch_norm_backward(dy, x, weight, mean, var, mean, invstd, /*train=*/false, ctx->saved_data["eps"].toDouble(),
                                          {true, true, true});
    torch::Tensor global = torch::cat({grad_bias, grad_weight / invstd}).to(torch::kFloat64);
    reducer->SumInPlace(global);
    // The statistics' part: dx = dy invstd w - invstd w (mean(dy) + (x - mean) invstd^2 mean(dy (x - mean))), over the global batch.
    const torch::Tensor mean_dy = (global.slice(0, 0, C) / n).to(torch::kFloat32);
    const torch::Tensor proj = (global.slice(0, C, 2 * C) / n).to(torch::kFloat32) * invstd * invstd;
    const torch::Tensor scale = invstd * weight;
    const torch::Tensor a = scale * proj, b = scale * (mean_dy - mean * proj);
    const torch::Tensor dx = dx_direct - torch::addcmul(b.view({1, C, 1, 1}), x, a.view({1, C, 1, 1}));
    return {dx, grad_weight, grad_bias, torch::Tensor(), torch::Tensor()};
  }
};

}  // namespace

torch::Tensor SyncBatchNorm(torch::nn::BatchNorm2d& bn, const torch::Tensor& x, BatchStatsReducer& reducer) {
  return SyncBatchNormFunction::apply(x, bn->weight, bn->bias, bn.get(), &reducer);
}

void SynchroniseBatchNorm(Fcn& net, BatchStatsReducer* reducer) {
  net->sync = reducer;
  for (ResidualBlock* b : {&net->down1, &net->mid1, &net->mid2, &net->mid3, &net->mid4, &net->up1}) (*b)->sync = reducer;
}

Fcn MakeMapNetwork(const NetworkOptions& options) {
  NetworkOptions map_options = options;
  map_options.fine_input = false;  // the matching network's alone
  Fcn net(kInputChannels, 1, map_options);
  ApplyMemoryFormat(net);
  return net;
}

Fcn MakeMatchingNetwork(const NetworkOptions& options) {
  Fcn net(kInputChannels, options.descriptor_dim, options);
  ApplyMemoryFormat(net);
  return net;
}

void ApplyMemoryFormat(Fcn& net) {
  if (!net->channels_last) return;
  torch::NoGradGuard no_grad;
  for (auto& p : net->parameters())
    if (p.dim() == 4) p.set_data(p.data().contiguous(at::MemoryFormat::ChannelsLast));
}

int64_t ParameterCount(torch::nn::Module& module) {
  int64_t n = 0;
  for (const auto& p : module.parameters()) n += p.numel();
  return n;
}

torch::Tensor InputTensor(const std::vector<cv::Mat>& inputs) {
  if (inputs.empty()) throw InputError("InputTensor: no images");
  const int rows = inputs[0].rows, cols = inputs[0].cols;
  torch::Tensor t = torch::empty({static_cast<int64_t>(inputs.size()), rows, cols, kInputChannels}, torch::kFloat32);
  for (size_t i = 0; i < inputs.size(); ++i) {
    const cv::Mat& m = inputs[i];
    if (m.type() != CV_32FC2 || m.rows != rows || m.cols != cols)
      throw InputError(fmt::format("InputTensor: image {} is {}x{} type {}, expected {}x{} CV_32FC2", i, m.rows, m.cols, m.type(), rows, cols));
    const cv::Mat c = m.isContinuous() ? m : m.clone();
    std::memcpy(t[i].data_ptr<float>(), c.ptr<float>(), sizeof(float) * rows * cols * kInputChannels);
  }
  return t.permute({0, 3, 1, 2});  // NHWC storage seen as NCHW: already channels-last
}

torch::Tensor Normalise(const torch::Tensor& raw, const Normalisation& n, bool channels_last) {
  const torch::Tensor mean = torch::tensor({static_cast<float>(n.gray_mean), static_cast<float>(n.height_mean)}).view({1, 2, 1, 1});
  const torch::Tensor inv = torch::tensor({static_cast<float>(1 / n.gray_std), static_cast<float>(1 / n.height_std)}).view({1, 2, 1, 1});
  torch::Tensor y = (raw - mean.to(raw.device())) * inv.to(raw.device());
  return y.contiguous(channels_last ? at::MemoryFormat::ChannelsLast : at::MemoryFormat::Contiguous);
}

torch::Tensor RotateImages(const torch::Tensor& raw, const std::vector<double>& angles) {
  const int64_t b = raw.size(0), h = raw.size(2), w = raw.size(3);
  if (static_cast<int64_t>(angles.size()) != b) throw InputError(fmt::format("RotateImages: {} angles for {} images", angles.size(), b));
  // Output pixel u samples the input at c + R(-a)(u - c). In grid_sample's normalised
  // coordinates (x_n = x / (W/2) - 1 with align_corners = false, x continuous) that is the
  // matrix below.
  torch::Tensor theta = torch::zeros({b, 2, 3}, torch::kFloat32);
  auto acc = theta.accessor<float, 3>();
  for (int64_t i = 0; i < b; ++i) {
    const double ca = std::cos(angles[i]), sa = std::sin(angles[i]);
    acc[i][0][0] = ca;
    acc[i][0][1] = sa * h / w;
    acc[i][1][0] = -sa * w / h;
    acc[i][1][1] = ca;
  }
  namespace F = torch::nn::functional;
  const torch::Tensor grid = F::affine_grid(theta.to(raw.device()), {b, raw.size(1), h, w}, /*align_corners=*/false);
  return F::grid_sample(raw.contiguous(), grid,
                        F::GridSampleFuncOptions().mode(torch::kBilinear).padding_mode(torch::kZeros).align_corners(false));
}

Fcn MakeNetwork(const std::string& name, const NetworkOptions& options) {
  if (name == "suction" || name == "place") return MakeMapNetwork(options);
  if (name == "matching") return MakeMatchingNetwork(options);
  throw InputError(fmt::format("--nets: unknown network \"{}\" (suction, place, matching)", name));
}

std::string TorchErrorLine(const std::exception& e) {
  const auto* c10_error = dynamic_cast<const c10::Error*>(&e);
  std::string what = c10_error ? c10_error->what_without_backtrace() : e.what();
  if (const auto nl = what.find('\n'); nl != std::string::npos) what.resize(nl);
  return PrintableText(what);
}

namespace {

// torch::save into memory, then one atomic write.
template <typename T>
void SaveTorchArchive(T& value, const std::filesystem::path& path, const char* what) {
  std::ostringstream bytes;
  try {
    torch::save(value, bytes);
  } catch (const c10::Error& e) {
    throw InputError(fmt::format("{}: cannot write {}: {}", path.string(), what, e.what_without_backtrace()));
  }
  WriteFileAtomic(path, bytes.str());
}

}  // namespace

void SaveNetwork(Fcn& net, const std::filesystem::path& path) { SaveTorchArchive(net, path, "network weights"); }

void SaveOptimizer(torch::optim::Optimizer& optimizer, const std::filesystem::path& path) {
  SaveTorchArchive(optimizer, path, "the optimiser state");
}

void LoadNetwork(Fcn& net, const std::filesystem::path& path) {
  std::istringstream archive(ReadTorchArchive(path, "network weights"));
  // libtorch replaces each tensor by the stored one without comparing shapes: check them, so
  // that weights of another profile never load silently.
  std::vector<std::pair<std::string, std::vector<int64_t>>> shapes;
  for (const auto& p : net->named_parameters()) shapes.emplace_back(p.key(), p.value().sizes().vec());
  for (const auto& b : net->named_buffers()) shapes.emplace_back(b.key(), b.value().sizes().vec());
  try {
    torch::load(net, archive);
  } catch (const c10::Error& e) {
    throw InputError(fmt::format("{}: cannot read network weights: {}", path.string(), TorchErrorLine(e)));
  } catch (const std::exception& e) {  // TorchScript's own errors (a corrupt archive's type names)
    throw InputError(fmt::format("{}: cannot read network weights: {}", path.string(), TorchErrorLine(e)));
  }
  size_t i = 0;
  auto check = [&](const std::string& name, const torch::Tensor& t) {
    if (t.sizes().vec() != shapes[i].second)
      throw InputError(fmt::format("{}: cannot read network weights: {} is [{}], this network's is [{}] (another profile or size?)",
                                   path.string(), name, fmt::join(t.sizes().vec(), ", "), fmt::join(shapes[i].second, ", ")));
    ++i;
  };
  for (const auto& p : net->named_parameters()) check(p.key(), p.value());
  for (const auto& b : net->named_buffers()) check(b.key(), b.value());
  ApplyMemoryFormat(net);
}

bool CanGrow(const NetworkOptions& from, const NetworkOptions& to, std::string* why) {
  if (from.skip_connections && !to.skip_connections) {
    if (why) *why = "it has skip connections, this run's network has none";
    return false;
  }
  if (from.fine_input && !to.fine_input) {
    if (why) *why = "it has fine inputs, this run's network has none";
    return false;
  }
  NetworkOptions same = from;
  same.skip_connections = to.skip_connections;
  same.fine_input = to.fine_input;
  if (ToJson(same) != ToJson(to)) {
    if (why) *why = fmt::format("its network options ({} profile) differ from this run's ({} profile)", from.profile, to.profile);
    return false;
  }
  return true;
}

void GrowFrom(Fcn& net, const NetworkOptions& net_options, const std::filesystem::path& path, const NetworkOptions& from) {
  std::string why;
  if (!CanGrow(from, net_options, &why)) throw InputError(fmt::format("{}: cannot start from these weights: {}", path.string(), why));
  NetworkOptions saved_options = from;
  if (!net->fine_stem) saved_options.fine_input = false;  // a map network: fine inputs are the matching network's
  if (from.skip_connections == net_options.skip_connections && saved_options.fine_input == static_cast<bool>(net->fine_stem)) {
    LoadNetwork(net, path);
    return;
  }
  Fcn saved(kInputChannels, static_cast<int>(net->head->options.out_channels()), saved_options);
  LoadNetwork(saved, path);
  torch::NoGradGuard no_grad;
  const auto params = net->named_parameters(), buffers = net->named_buffers();
  for (const auto& p : saved->named_parameters()) {
    torch::Tensor to = params[p.key()];
    // The stem of a network grown a fine stem takes more input channels: the saved ones first.
    if (to.dim() == 4 && p.value().dim() == 4 && to.size(1) > p.value().size(1)) to = to.narrow(1, 0, p.value().size(1));
    to.copy_(p.value());
  }
  for (const auto& b : saved->named_buffers()) buffers[b.key()].copy_(b.value());
  ApplyMemoryFormat(net);
}

}  // namespace form2fit::nn
