#include "form2fit/nn/losses.h"

#include <fmt/format.h>

#include "form2fit/common/error.h"

namespace form2fit::nn {

torch::Tensor PixelBceLoss(const torch::Tensor& logits, const PixelLabels& labels) {
  if (labels.index.empty()) throw InputError("PixelBceLoss: no labelled pixels");
  const int64_t n = logits.numel();
  for (int64_t i : labels.index)
    if (i < 0 || i >= n) throw InputError(fmt::format("PixelBceLoss: pixel index {} outside the {} logits", i, n));
  const auto count = static_cast<int64_t>(labels.index.size());
  const torch::Tensor index = torch::from_blob(const_cast<int64_t*>(labels.index.data()), {count}, torch::kInt64).to(logits.device());
  const torch::Tensor target = torch::from_blob(const_cast<float*>(labels.target.data()), {count}, torch::kFloat32).to(logits.device());
  const torch::Tensor picked = logits.reshape({-1}).index_select(0, index);
  return torch::binary_cross_entropy_with_logits(picked, target);
}

ContrastiveTerms ContrastiveLoss(const torch::Tensor& a_match, const torch::Tensor& b_match, const torch::Tensor& a_non,
                                 const torch::Tensor& b_non, const LossOptions& o) {
  if (a_match.sizes() != b_match.sizes() || a_non.sizes() != b_non.sizes())
    throw InputError("ContrastiveLoss: paired descriptor tensors differ in shape");
  ContrastiveTerms t;
  const auto zero = torch::zeros({}, a_match.options());
  t.match = a_match.size(0) > 0 ? (a_match - b_match).pow(2).sum(1).mean() : zero;
  if (a_non.size(0) > 0) {
    // sqrt of a clamped square: finite gradient where two descriptors coincide.
    const torch::Tensor dist = (a_non - b_non).pow(2).sum(1).clamp_min(1e-12).sqrt();
    const torch::Tensor hinge = (o.margin - dist).clamp_min(0).pow(2);
    const torch::Tensor violating = hinge > 0;
    t.violating = violating.sum().item<int64_t>();
    if (o.hard_negatives)
      t.non_match = t.violating > 0 ? hinge.sum() / static_cast<double>(t.violating) : zero;
    else
      t.non_match = hinge.mean();
  } else {
    t.non_match = zero;
  }
  t.total = t.match + o.non_match_weight * t.non_match;
  return t;
}

}  // namespace form2fit::nn
