#pragma once
/// t-SNE (van der Maaten and Hinton 2008), exact O(N^2) gradient: the paper's Feature
/// Visualization reduces object descriptors to three dimensions with it and shows them as colours.
/// Exact is fine for the few thousand points a figure holds.

#include <cstdint>
#include <random>
#include <vector>

#include <Eigen/Core>

namespace form2fit::eval {

struct TsneOptions {
  int dims = 3;
  double perplexity = 30;
  int iterations = 1000;
  int exaggeration_iterations = 250;  ///< early exaggeration (x12) and momentum 0.5 this long, then 0.8.
  double exaggeration = 12;
  double learning_rate = 200;
  uint64_t seed = 0;
};

struct TsneResult {
  Eigen::MatrixXd embedding;  ///< N x dims.
  double kl_divergence = 0;   ///< KL(P || Q) at the end.
};

/// Embeds the rows of `points` (N x D). @throws InputError if N <= 3 * perplexity is not met
/// (too few points for the perplexity) or a value is not finite.
TsneResult Tsne(const Eigen::MatrixXd& points, const TsneOptions& options = {});

/// t-SNE of many points through a random subset: at most `max_points` rows of `points` (N x D),
/// drawn with `rng`, are embedded (the perplexity lowered to (m - 1) / 3 when the subset is small),
/// and every row takes the embedding of its nearest subset row (`nearest`, N indices into the
/// subset's rows of `tsne.embedding`). `eval tsne` and the inspector's t-SNE colours.
struct SubsetEmbedding {
  TsneResult tsne;
  std::vector<int> nearest;
};
/// @throws InputError as Tsne (too few points).
SubsetEmbedding EmbedThroughSubset(const Eigen::MatrixXd& points, int max_points, TsneOptions options, std::mt19937_64& rng);

/// Each column scaled to [0, 255] (its minimum to 0, maximum to 255), as the paper colours them.
Eigen::MatrixXd ToColours(const Eigen::MatrixXd& embedding);

}  // namespace form2fit::eval
