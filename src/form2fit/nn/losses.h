#pragma once
/// The training losses (paper, Sec. "Suction and Place Modules" and "Matching Module"). libtorch.

#include <vector>

#include <torch/torch.h>

#include "form2fit/common/random.h"
#include "form2fit/nn/options.h"
#include "form2fit/nn/training_data.h"

namespace form2fit::nn {

/// Labelled pixels of a batch of maps: flat indices (b * H * W + r * W + c) and 0/1 targets.
struct PixelLabels {
  std::vector<int64_t> index;
  std::vector<float> target;
  void Add(int64_t flat, bool positive) {
    index.push_back(flat);
    target.push_back(positive ? 1.f : 0.f);
  }
};

/// Labels of one suction or place image (`image` in a batch of h x w maps) for PixelBceLoss:
/// pixels within positive_radius of a positive point are positive; explicit negatives and
/// random pixels outside `exclude` (CV_8UC1, may be empty: the valid region for suction, this
/// step's hole for place) are negative, max(min_negatives, negatives_per_positive x positives).
void MapPixelLabels(const MapSample& s, int64_t image, int h, int w, int downsample, const LossOptions& o, const cv::Mat& exclude, Rng& rng,
                    PixelLabels& labels);

/// Binary cross-entropy on the labelled pixels of `logits` ([B, 1, H, W]), averaged over them.
/// @throws InputError if there are none or an index is out of range.
torch::Tensor PixelBceLoss(const torch::Tensor& logits, const PixelLabels& labels);
/// The same summed over the labelled pixels (a data-parallel step divides each rank's sum by the
/// global batch's label count). @throws InputError as PixelBceLoss.
torch::Tensor PixelBceSum(const torch::Tensor& logits, const PixelLabels& labels);

struct ContrastiveTerms {
  torch::Tensor total, match, non_match;
  int64_t violating = 0;  ///< non-matches closer than the margin.
};

/// The pixel-wise contrastive loss: matches (rows of `a_match` and `b_match`, [N, d]) pull
/// together by squared L2 distance, non-matches ([M, d] each) are pushed at least `margin` apart by
/// the squared hinge max(0, margin - ||a - b||)^2. The match term is the mean over matches; the
/// non-match term the mean over all non-matches, or with hard_negatives over the violating ones
/// only (zero when none violates); total = match + non_match_weight * non_match.
ContrastiveTerms ContrastiveLoss(const torch::Tensor& a_match, const torch::Tensor& b_match, const torch::Tensor& a_non,
                                 const torch::Tensor& b_non, const LossOptions& options);

/// ContrastiveLoss's sums and the counts it divides them by, so that a data-parallel step can
/// divide each rank's sums by the counts of the whole global batch (ContrastiveFromSums).
struct ContrastiveSums {
  torch::Tensor match, non_match;  ///< sum of squared match distances; sum of the non-match hinges.
  int64_t matches = 0;             ///< match pairs.
  int64_t non_matches = 0;         ///< the non-match term's divisor: the violating pairs with hard_negatives, else all.
  int64_t violating = 0;
};
ContrastiveSums ContrastiveSumsOf(const torch::Tensor& a_match, const torch::Tensor& b_match, const torch::Tensor& a_non,
                                  const torch::Tensor& b_non, const LossOptions& options);
/// The terms from sums and the divisors to use (one process: the sums' own counts); a term with
/// divisor 0 is zero.
ContrastiveTerms ContrastiveFromSums(const ContrastiveSums& sums, int64_t matches, int64_t non_matches, const LossOptions& options);

/// The placement scores of one anchor: `object` ([d, H, W], one object image's descriptors),
/// `pixels` (network pixels (row, col) of the object, the anchor first; those beyond `radius` of
/// it or off the grid of `stride` around it are left out, duplicates too), `kits` ([K, d, S, S],
/// the forwarded kit images of the pair). Every cell (k, r, c) scores
/// mean_o ||object(anchor + o) - kits[k](r + o_row, c + o_col)||^2 (zero descriptors outside the
/// image): the planner's object-patch distance (planning::ObjectPatch), its least the planner's
/// choice among these images.
struct PlacementScores {
  torch::Tensor mean_sq;                  ///< [K * S * S], cell k * S * S + r * S + c (CellIndex).
  std::vector<Eigen::Vector2i> offsets;   ///< the object pixels used, as offsets from the anchor.
  int64_t side = 0;                       ///< S.
};
/// A cell of the placement scores: kit image `image`, network pixel (row, col) `pixel`.
struct PlacementCell {
  int64_t image = 0;
  Eigen::Vector2i pixel = Eigen::Vector2i::Zero();
};
/// The flat index of a cell in kit images of side S, and back.
inline int64_t CellIndex(int64_t image, const Eigen::Vector2i& pixel, int64_t S) { return (image * S + pixel.x()) * S + pixel.y(); }
inline PlacementCell CellAt(int64_t cell, int64_t S) {
  return {cell / (S * S), Eigen::Vector2i(static_cast<int>((cell % (S * S)) / S), static_cast<int>(cell % S))};
}
/// @throws InputError if the anchor lies outside the object image or the shapes disagree.
PlacementScores PlacementScoresOf(const torch::Tensor& object, const std::vector<Eigen::Vector2i>& pixels, const torch::Tensor& kits, int radius,
                                  int stride);
/// The same for several anchors of one pair at once (`pixels[a]`: anchor a first, then the object
/// pixels), one convolution for all of them: what training computes for each pair. The kit
/// images are convolved channels-last (3x faster forward and backward than contiguous rows,
/// docs/BENCHMARKS.md).
std::vector<PlacementScores> PlacementScoresOf(const torch::Tensor& object, const std::vector<std::vector<Eigen::Vector2i>>& pixels,
                                               const torch::Tensor& kits, int radius, int stride);

/// The placement cross-entropy of one anchor (LossOptions::placement_weight): `object` ([d, H, W],
/// one object image's descriptors), `pixels` (network pixels (row, col) of the object, the anchor
/// first; those beyond `radius` of it or off the grid of `stride` around it are left out,
/// duplicates too), `kits` ([K, d, S, S], the
/// forwarded kit images of the pair). Every cell (k, r, c) scores
/// -mean_o ||object(anchor + o) - kits[k](r + o_row, c + o_col)||^2 / temperature (zero
/// descriptors outside the image); the loss is -log softmax at `target` (k * S * S + r * S + c).
/// @throws InputError if the anchor or target lies outside its image.
torch::Tensor PlacementCrossEntropy(const torch::Tensor& object, const std::vector<Eigen::Vector2i>& pixels, const torch::Tensor& kits,
                                    int64_t target, int radius, int stride, double temperature);

/// A share of the placement cross-entropy's target: a cell (k * S * S + r * S + c) and its weight.
struct PlacementTarget {
  int64_t cell = 0;
  double weight = 1;
};
/// The same with the target shared between cells (LossOptions::neighbour_turns: the true turn's
/// cell and its neighbouring bin's): -sum_i w_i log softmax(cell_i) / sum_i w_i, the cross-entropy
/// against that distribution. One target of weight 1 is the overload above.
/// @throws InputError if a cell lies outside the kit images, a weight is negative or all are zero.
torch::Tensor PlacementCrossEntropy(const torch::Tensor& object, const std::vector<Eigen::Vector2i>& pixels, const torch::Tensor& kits,
                                    const std::vector<PlacementTarget>& targets, int radius, int stride, double temperature);
/// The same on scores already computed: -sum_i w_i log softmax(-mean_sq / temperature)(cell_i) / sum_i w_i.
torch::Tensor PlacementCrossEntropy(const PlacementScores& scores, const std::vector<PlacementTarget>& targets, double temperature);

/// The planner's wrong winners on a training pair (LossOptions::mined_winners): the `count` cells
/// of least score that lie at least `separation` network pixels from every target cell of
/// positive weight in the same kit image, and from every winner already taken there (so that
/// each is a mode of its own, not the next cell of one valley), in increasing score. When the
/// planner would choose wrong, the first is its choice. Read from the scores' values (no
/// gradient).
std::vector<int64_t> WrongWinners(const PlacementScores& scores, const std::vector<PlacementTarget>& targets, double separation, int count);

}  // namespace form2fit::nn
