#include "form2fit/nn/losses.h"

#include <algorithm>
#include <cmath>

#include <gtest/gtest.h>

#include "form2fit/common/error.h"

namespace form2fit::nn {
namespace {

TEST(PixelBce, ConfidentCorrectLogitsGiveNearZeroAndUndecidedGiveLog2) {
  torch::Tensor logits = torch::zeros({1, 1, 2, 2});
  PixelLabels labels;
  labels.Add(0, true);
  labels.Add(3, false);
  EXPECT_NEAR(PixelBceLoss(logits, labels).item<double>(), std::log(2.0), 1e-6);
  logits[0][0][0][0] = 20;
  logits[0][0][1][1] = -20;
  EXPECT_LT(PixelBceLoss(logits, labels).item<double>(), 1e-6);
  logits[0][0][0][0] = -20;  // a confident mistake costs about 20
  EXPECT_NEAR(PixelBceLoss(logits, labels).item<double>(), 10.0, 1e-3);
}

TEST(PixelBce, UnlabelledPixelsDoNotCount) {
  torch::Tensor logits = torch::full({1, 1, 2, 2}, -30.0);
  logits[0][0][0][1] = 30;  // unlabelled and wrong-looking: ignored
  PixelLabels labels;
  labels.Add(0, false);
  EXPECT_LT(PixelBceLoss(logits, labels).item<double>(), 1e-9);
}

TEST(Contrastive, MatchesCostSquaredDistanceAndFarNonMatchesNothing) {
  LossOptions o;
  o.margin = 2;
  o.hard_negatives = false;
  const torch::Tensor a = torch::tensor({{0.0, 0.0}, {1.0, 1.0}});
  const torch::Tensor b = torch::tensor({{3.0, 4.0}, {1.0, 1.0}});  // distances 5 and 0
  const torch::Tensor far_a = torch::tensor({{0.0, 0.0}}), far_b = torch::tensor({{0.0, 3.0}});  // 3 > margin
  const ContrastiveTerms t = ContrastiveLoss(a, b, far_a, far_b, o);
  EXPECT_NEAR(t.match.item<double>(), (25.0 + 0.0) / 2, 1e-9);
  EXPECT_EQ(t.non_match.item<double>(), 0.0);
  EXPECT_EQ(t.violating, 0);
  // Identical matches cost exactly nothing.
  EXPECT_EQ(ContrastiveLoss(a, a, far_a, far_b, o).total.item<double>(), 0.0);
}

TEST(Contrastive, CloseNonMatchesPayTheSquaredHingeAndHardMiningAveragesOverViolators) {
  LossOptions o;
  o.margin = 2;
  o.non_match_weight = 1;
  const torch::Tensor na = torch::tensor({{0.0, 0.0}, {0.0, 0.0}}), nb = torch::tensor({{0.0, 0.5}, {0.0, 5.0}});
  const torch::Tensor none = torch::zeros({0, 2});
  o.hard_negatives = false;
  EXPECT_NEAR(ContrastiveLoss(none, none, na, nb, o).non_match.item<double>(), (1.5 * 1.5 + 0) / 2, 1e-6);
  o.hard_negatives = true;
  const ContrastiveTerms t = ContrastiveLoss(none, none, na, nb, o);
  EXPECT_NEAR(t.non_match.item<double>(), 1.5 * 1.5, 1e-6);
  EXPECT_EQ(t.violating, 1);
  EXPECT_GE(t.total.item<double>(), 0.0);
}

TEST(Contrastive, CoincidentNonMatchesHaveAFiniteGradient) {
  LossOptions o;
  torch::Tensor a = torch::zeros({1, 3}, torch::requires_grad());
  const torch::Tensor b = torch::zeros({1, 3});
  const torch::Tensor none = torch::zeros({0, 3});
  ContrastiveLoss(none, none, a, b, o).total.backward();
  EXPECT_TRUE(torch::isfinite(a.grad()).all().item<bool>());
}

TEST(PlacementCrossEntropy, IsTheSoftmaxOfMeanSquaredDistancesOverEveryCell) {
  // The definition by brute force: every kit cell (k, r, c) scores -mean_o ||a_o - kit_k(r + o)||^2 / T
  // (zero outside the image), over the object's pixels on the stride's grid within the radius.
  torch::manual_seed(3);
  const int d = 3, H = 9, W = 9, K = 2, S = 7, radius = 4, stride = 2;
  const double T = 0.5;
  const torch::Tensor object = torch::randn({d, H, W});
  const torch::Tensor kits = torch::randn({K, d, S, S});
  const Eigen::Vector2i anchor(4, 4);
  std::vector<Eigen::Vector2i> pixels = {anchor};
  for (int r = 1; r < 8; ++r)
    for (int c = 2; c < 7; ++c) pixels.emplace_back(r, c);  // includes off-grid and far pixels, dropped
  std::vector<Eigen::Vector2i> used;
  for (const auto& p : pixels) {
    const Eigen::Vector2i o = p - anchor;
    if (o.squaredNorm() <= radius * radius && o.x() % stride == 0 && o.y() % stride == 0 &&
        std::find(used.begin(), used.end(), o) == used.end())
      used.push_back(o);
  }
  ASSERT_GT(used.size(), 4u);
  auto oa = object.accessor<float, 3>();
  auto ka = kits.accessor<float, 4>();
  std::vector<double> score;
  for (int k = 0; k < K; ++k)
    for (int r = 0; r < S; ++r)
      for (int c = 0; c < S; ++c) {
        double sum = 0;
        for (const auto& o : used)
          for (int x = 0; x < d; ++x) {
            const int kr = r + o.x(), kc = c + o.y();
            const double b = kr >= 0 && kr < S && kc >= 0 && kc < S ? ka[k][x][kr][kc] : 0.0;
            sum += std::pow(oa[x][anchor.x() + o.x()][anchor.y() + o.y()] - b, 2);
          }
        score.push_back(-sum / used.size() / T);
      }
  double top = *std::max_element(score.begin(), score.end()), z = 0;
  for (double s : score) z += std::exp(s - top);
  for (const int64_t target : {int64_t{0}, int64_t{17}, int64_t{K * S * S - 1}}) {
    const double expected = top + std::log(z) - score[target];
    EXPECT_NEAR(PlacementCrossEntropy(object, pixels, kits, target, radius, stride, T).item<double>(), expected, 1e-3) << target;
  }
}

TEST(PlacementCrossEntropy, TheTrueCellWinsWhenTheKitHoldsTheObjectThere) {
  torch::manual_seed(5);
  const int d = 4, S = 12;
  const torch::Tensor object = torch::randn({d, 10, 10});
  torch::Tensor kits = torch::randn({3, d, S, S});
  // Rotation 1, centre (6, 5) holds the object's descriptors around the anchor (5, 5).
  std::vector<Eigen::Vector2i> pixels = {{5, 5}};
  for (int r = 3; r <= 7; ++r)
    for (int c = 3; c <= 7; ++c) {
      pixels.emplace_back(r, c);
      kits.index_put_({1, torch::indexing::Slice(), r + 1, c}, object.index({torch::indexing::Slice(), r, c}));
    }
  const int64_t truth = 1 * S * S + 6 * S + 5, wrong = 0 * S * S + 6 * S + 5;
  const double right = PlacementCrossEntropy(object, pixels, kits, truth, 2, 1, 0.25).item<double>();
  EXPECT_LT(right, 0.01);
  EXPECT_GT(PlacementCrossEntropy(object, pixels, kits, wrong, 2, 1, 0.25).item<double>(), 5.0);
  EXPECT_THROW(PlacementCrossEntropy(object, pixels, kits, 3 * S * S, 2, 1, 0.25), InputError);
}

}  // namespace
TEST(PlacementCrossEntropy, ASharedTargetIsTheWeightedMeanOfItsCellsLosses) {
  // neighbour_turns: the cross-entropy against a distribution over cells, the weights normalised.
  torch::manual_seed(7);
  const int d = 3, S = 8;
  const torch::Tensor object = torch::randn({d, 9, 9});
  const torch::Tensor kits = torch::randn({4, d, S, S});
  std::vector<Eigen::Vector2i> pixels = {{4, 4}};
  for (int r = 2; r <= 6; ++r)
    for (int c = 2; c <= 6; ++c) pixels.emplace_back(r, c);
  const int64_t a = 0 * S * S + 3 * S + 4, b = 3 * S * S + 5 * S + 2;
  auto hard = [&](int64_t cell) { return PlacementCrossEntropy(object, pixels, kits, cell, 2, 1, 0.25).item<double>(); };
  auto soft = [&](double wa, double wb) {
    return PlacementCrossEntropy(object, pixels, kits, std::vector<PlacementTarget>{{a, wa}, {b, wb}}, 2, 1, 0.25).item<double>();
  };
  EXPECT_NEAR(soft(0.7, 0.3), 0.7 * hard(a) + 0.3 * hard(b), 1e-4);
  EXPECT_NEAR(soft(1.4, 0.6), soft(0.7, 0.3), 1e-5);
  EXPECT_NEAR(soft(1.0, 0.0), hard(a), 1e-5);
  EXPECT_THROW(soft(-0.1, 1.1), InputError);
  EXPECT_THROW(soft(0, 0), InputError);
}

}  // namespace form2fit::nn
