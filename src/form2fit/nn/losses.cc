#include "form2fit/nn/losses.h"

#include <cmath>
#include <numeric>
#include <set>

#include <fmt/format.h>

#include "form2fit/nn/inputs.h"

#include "form2fit/common/error.h"

namespace form2fit::nn {

/// Labels of one suction or place image (docs/NETWORKS.md): pixels within positive_radius of a
/// positive point are positive; explicit negatives and random pixels outside `exclude` (the
/// valid region for suction, this step's hole for place) are negative.
void MapPixelLabels(const MapSample& s, int64_t image, int h, int w, int ds, const LossOptions& o, const cv::Mat& exclude, Rng& rng,
                  PixelLabels& labels) {
  cv::Mat positive = cv::Mat::zeros(h, w, CV_8UC1);
  int n_pos = 0;
  const double radius = o.positive_radius;
  for (const auto& p : s.positives) {
    const Eigen::Vector2d u = ToNetworkRc(p, ds);
    int pr, pc;
    if (PixelOf(u, h, w, pr, pc) && !positive.at<uint8_t>(pr, pc)) {
      positive.at<uint8_t>(pr, pc) = 1;
      labels.Add(Flat(image, pr, pc, h, w), true);
      ++n_pos;
    }
    const int span = static_cast<int>(std::ceil(radius));
    for (int r = std::max(0, pr - span); r <= std::min(h - 1, pr + span); ++r)
      for (int c = std::max(0, pc - span); c <= std::min(w - 1, pc + span); ++c) {
        if (positive.at<uint8_t>(r, c)) continue;
        if (std::hypot(r + 0.5 - u.x(), c + 0.5 - u.y()) > radius) continue;
        positive.at<uint8_t>(r, c) = 1;
        labels.Add(Flat(image, r, c, h, w), true);
        ++n_pos;
      }
  }
  for (const auto& n : s.negatives) {
    int r, c;
    if (PixelOf(ToNetworkRc(n, ds), h, w, r, c) && !positive.at<uint8_t>(r, c)) labels.Add(Flat(image, r, c, h, w), false);
  }
  const int want = std::max(o.min_negatives, o.negatives_per_positive * n_pos);
  int got = 0;
  for (int attempt = 0; attempt < want * 20 && got < want; ++attempt) {
    const int r = UniformInt(rng, 0, h - 1), c = UniformInt(rng, 0, w - 1);
    if (positive.at<uint8_t>(r, c) || (!exclude.empty() && exclude.at<uint8_t>(r, c))) continue;
    labels.Add(Flat(image, r, c, h, w), false);
    ++got;
  }
}

torch::Tensor PixelBceSum(const torch::Tensor& logits, const PixelLabels& labels) {
  if (labels.index.empty()) throw InputError("PixelBceLoss: no labelled pixels");
  const int64_t n = logits.numel();
  for (int64_t i : labels.index)
    if (i < 0 || i >= n) throw InputError(fmt::format("PixelBceLoss: pixel index {} outside the {} logits", i, n));
  const auto count = static_cast<int64_t>(labels.index.size());
  const torch::Tensor index = torch::from_blob(const_cast<int64_t*>(labels.index.data()), {count}, torch::kInt64).to(logits.device());
  const torch::Tensor target = torch::from_blob(const_cast<float*>(labels.target.data()), {count}, torch::kFloat32).to(logits.device());
  const torch::Tensor picked = logits.reshape({-1}).index_select(0, index);
  return torch::binary_cross_entropy_with_logits(picked, target, {}, {}, at::Reduction::Sum);
}

torch::Tensor PixelBceLoss(const torch::Tensor& logits, const PixelLabels& labels) {
  return PixelBceSum(logits, labels) / static_cast<double>(labels.index.size());
}

ContrastiveSums ContrastiveSumsOf(const torch::Tensor& a_match, const torch::Tensor& b_match, const torch::Tensor& a_non,
                                  const torch::Tensor& b_non, const LossOptions& o) {
  if (a_match.sizes() != b_match.sizes() || a_non.sizes() != b_non.sizes())
    throw InputError("ContrastiveLoss: paired descriptor tensors differ in shape");
  ContrastiveSums s;
  const auto zero = torch::zeros({}, a_match.options());
  s.matches = a_match.size(0);
  s.match = s.matches > 0 ? (a_match - b_match).pow(2).sum() : zero;
  if (a_non.size(0) > 0) {
    // sqrt of a clamped square: finite gradient where two descriptors coincide.
    const torch::Tensor dist = (a_non - b_non).pow(2).sum(1).clamp_min(1e-12).sqrt();
    const torch::Tensor hinge = (o.margin - dist).clamp_min(0).pow(2);
    s.violating = (hinge > 0).sum().item<int64_t>();
    s.non_match = hinge.sum();
    s.non_matches = o.hard_negatives ? s.violating : a_non.size(0);
  } else {
    s.non_match = zero;
  }
  return s;
}

ContrastiveTerms ContrastiveFromSums(const ContrastiveSums& s, int64_t matches, int64_t non_matches, const LossOptions& o) {
  ContrastiveTerms t;
  t.match = matches > 0 ? s.match / static_cast<double>(matches) : torch::zeros_like(s.match);
  t.non_match = non_matches > 0 ? s.non_match / static_cast<double>(non_matches) : torch::zeros_like(s.non_match);
  t.violating = s.violating;
  t.total = t.match + o.non_match_weight * t.non_match;
  return t;
}

ContrastiveTerms ContrastiveLoss(const torch::Tensor& a_match, const torch::Tensor& b_match, const torch::Tensor& a_non,
                                 const torch::Tensor& b_non, const LossOptions& o) {
  const ContrastiveSums s = ContrastiveSumsOf(a_match, b_match, a_non, b_non, o);
  return ContrastiveFromSums(s, s.matches, s.non_matches, o);
}

torch::Tensor PlacementCrossEntropy(const torch::Tensor& object, const std::vector<Eigen::Vector2i>& pixels, const torch::Tensor& kits,
                                    int64_t target, int radius, int stride, double temperature) {
  return PlacementCrossEntropy(object, pixels, kits, std::vector<PlacementTarget>{{target, 1.0}}, radius, stride, temperature);
}

PlacementScores PlacementScoresOf(const torch::Tensor& object, const std::vector<Eigen::Vector2i>& pixels, const torch::Tensor& kits, int radius,
                                  int stride) {
  return PlacementScoresOf(object, std::vector<std::vector<Eigen::Vector2i>>{pixels}, kits, radius, stride).front();
}

std::vector<PlacementScores> PlacementScoresOf(const torch::Tensor& object, const std::vector<std::vector<Eigen::Vector2i>>& pixels,
                                               const torch::Tensor& kits, int radius, int stride) {
  if (radius < 0 || stride < 1) throw InputError(fmt::format("PlacementCrossEntropy: radius {} and stride {}", radius, stride));
  if (object.dim() != 3 || kits.dim() != 4 || kits.size(1) != object.size(0) || kits.size(2) != kits.size(3))
    throw InputError("PlacementCrossEntropy: object must be [d, H, W] and kits [K, d, S, S] with the same d");
  const int64_t H = object.size(1), W = object.size(2), d = object.size(0);
  const int half = radius / stride, side = 2 * half + 1;
  const auto opts = torch::TensorOptions().dtype(torch::kInt64).device(object.device());
  std::vector<PlacementScores> out(pixels.size());
  std::vector<torch::Tensor> kernels, masks, object_sq;
  std::vector<int64_t> counts;
  for (size_t a = 0; a < pixels.size(); ++a) {
    const std::vector<Eigen::Vector2i>& px = pixels[a];
    if (px.empty() || px[0].x() < 0 || px[0].x() >= H || px[0].y() < 0 || px[0].y() >= W)
      throw InputError("PlacementCrossEntropy: the anchor lies outside the object image");
    out[a].side = kits.size(2);
    const Eigen::Vector2i anchor = px[0];
    // The object's pixels around the anchor on the stride's grid, once each, as flat indices into
    // the object image and into the (side x side) kernel, dilated by the stride.
    std::set<std::pair<int, int>> seen;
    std::vector<int64_t> in_object, in_kernel;
    for (const auto& p : px) {
      const Eigen::Vector2i o = p - anchor;
      if (o.squaredNorm() > radius * radius || o.x() % stride || o.y() % stride || p.x() < 0 || p.x() >= H || p.y() < 0 || p.y() >= W ||
          !seen.insert({o.x(), o.y()}).second)
        continue;
      in_object.push_back(p.x() * W + p.y());
      in_kernel.push_back((o.x() / stride + half) * side + (o.y() / stride + half));
      out[a].offsets.push_back(o);
    }
    const torch::Tensor values = object.reshape({d, H * W}).index_select(1, torch::tensor(in_object, opts));  // [d, n]
    const torch::Tensor kernel_index = torch::tensor(in_kernel, opts);
    kernels.push_back(torch::zeros({d, side * side}, object.options()).index_copy(1, kernel_index, values).reshape({d, side, side}));
    masks.push_back(torch::zeros({side * side}, object.options()).index_fill(0, kernel_index, 1.0).reshape({1, side, side}));
    object_sq.push_back(values.pow(2).sum());
    counts.push_back(static_cast<int64_t>(in_object.size()));
  }
  namespace F = torch::nn::functional;
  const auto conv = F::Conv2dFuncOptions().padding(half * stride).dilation(stride);
  const torch::Tensor kit = kits.contiguous(torch::MemoryFormat::ChannelsLast);
  const torch::Tensor cross = F::conv2d(kit, torch::stack(kernels), conv);                      // [K, A, S, S]
  const torch::Tensor kit_sq = F::conv2d(kit.pow(2).sum(1, true), torch::stack(masks), conv);  // [K, A, S, S]
  for (size_t a = 0; a < pixels.size(); ++a) {
    const auto i = static_cast<int64_t>(a);
    out[a].mean_sq = ((object_sq[a] + kit_sq.select(1, i) - 2 * cross.select(1, i)) / static_cast<double>(counts[a])).reshape({-1});
  }
  return out;
}

torch::Tensor PlacementCrossEntropy(const torch::Tensor& object, const std::vector<Eigen::Vector2i>& pixels, const torch::Tensor& kits,
                                    const std::vector<PlacementTarget>& targets, int radius, int stride, double temperature) {
  return PlacementCrossEntropy(PlacementScoresOf(object, pixels, kits, radius, stride), targets, temperature);
}

torch::Tensor PlacementCrossEntropy(const PlacementScores& scores, const std::vector<PlacementTarget>& targets, double temperature) {
  const int64_t cells = scores.mean_sq.size(0);
  double weight_sum = 0;
  for (const PlacementTarget& t : targets) {
    if (t.cell < 0 || t.cell >= cells) throw InputError(fmt::format("PlacementCrossEntropy: target {} outside the kit cells", t.cell));
    if (!(t.weight >= 0)) throw InputError(fmt::format("PlacementCrossEntropy: target {} has the weight {}", t.cell, t.weight));
    weight_sum += t.weight;
  }
  if (!(weight_sum > 0)) throw InputError("PlacementCrossEntropy: no target of positive weight");
  const torch::Tensor log_p = torch::log_softmax(-scores.mean_sq / temperature, 0);
  std::vector<int64_t> index;
  std::vector<float> weights;
  for (const PlacementTarget& t : targets) {
    index.push_back(t.cell);
    weights.push_back(static_cast<float>(t.weight / weight_sum));
  }
  const auto opts = torch::TensorOptions().dtype(torch::kInt64).device(scores.mean_sq.device());
  const torch::Tensor w = torch::tensor(weights, scores.mean_sq.options());
  return -(log_p.index_select(0, torch::tensor(index, opts)) * w).sum();
}

std::vector<int64_t> WrongWinners(const PlacementScores& scores, const std::vector<PlacementTarget>& targets, double separation, int count) {
  if (count <= 0) return {};
  const int64_t S = scores.side, cells = scores.mean_sq.size(0);
  const torch::Tensor values = scores.mean_sq.detach().to(torch::kCPU, torch::kFloat).contiguous();
  const float* v = values.data_ptr<float>();
  // Taken cells, the targets first: a cell is free when it lies `separation` or more from each
  // taken cell of its own kit image.
  std::vector<int64_t> taken, out;
  for (const PlacementTarget& t : targets)
    if (t.weight > 0) taken.push_back(t.cell);
  auto free = [&](int64_t cell) {
    const PlacementCell c = CellAt(cell, S);
    for (const int64_t t : taken) {
      const PlacementCell o = CellAt(t, S);
      if (o.image == c.image && (o.pixel - c.pixel).cast<double>().norm() < separation) return false;
    }
    return true;
  };
  std::vector<int64_t> order(static_cast<size_t>(cells));
  std::iota(order.begin(), order.end(), int64_t{0});
  std::stable_sort(order.begin(), order.end(), [&](int64_t a, int64_t b) { return v[a] < v[b]; });
  for (const int64_t cell : order) {
    if (static_cast<int>(out.size()) >= count) break;
    if (!std::isfinite(v[cell]) || !free(cell)) continue;
    out.push_back(cell);
    taken.push_back(cell);
  }
  return out;
}

}  // namespace form2fit::nn
