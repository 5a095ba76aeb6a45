#include "form2fit/nn/losses.h"

#include <cmath>

#include <gtest/gtest.h>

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

}  // namespace
}  // namespace form2fit::nn
