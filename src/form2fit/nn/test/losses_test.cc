#include "form2fit/nn/losses.h"

#include <algorithm>
#include <cmath>

#include <gtest/gtest.h>

#include "form2fit/common/error.h"
#include "form2fit/nn/inputs.h"
#include "form2fit/planning/planner.h"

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

/// A hand-made training pair for the mined winners: an object blob of 15 pixels (rows 4-8, cols
/// 5-7 of a 12 x 12 image) about the anchor (6, 6), four kit images of 14 x 14 (rotations 0, 90,
/// 180, 270 degrees) of noise, the object's descriptors written under the true cell (rotation 0,
/// centre (7, 6)) and under a wrong one (rotation 2, centre (5, 8)), `truth_noise` and
/// `wrong_noise` added to each copy.
struct MinedPair {
  static constexpr int d = 4, H = 12, K = 4, S = 14;
  torch::Tensor object, kits;
  std::vector<Eigen::Vector2i> pixels;  // the anchor first
  int64_t truth = 0 * S * S + 7 * S + 6, wrong = 2 * S * S + 5 * S + 8;
  MinedPair(double truth_noise, double wrong_noise) {
    torch::manual_seed(11);
    object = torch::randn({d, H, H});
    kits = torch::randn({K, d, S, S});
    pixels = {{6, 6}};
    for (int r = 4; r <= 8; ++r)
      for (int c = 5; c <= 7; ++c) pixels.emplace_back(r, c);
    for (const auto& [cell, noise] : {std::pair{truth, truth_noise}, std::pair{wrong, wrong_noise}})
      for (const auto& p : pixels) {
        const int64_t k = cell / (S * S), r = (cell % (S * S)) / S + p.x() - 6, c = cell % S + p.y() - 6;
        using torch::indexing::Slice;
        kits.index_put_({k, Slice(), r, c}, object.index({Slice(), p.x(), p.y()}) + noise * torch::randn({d}));
      }
  }
  static nn::DescriptorMap Map(const torch::Tensor& chw) {  // [d, h, w] -> the planner's row-major (h, w, d)
    const torch::Tensor hwc = chw.permute({1, 2, 0}).contiguous();
    nn::DescriptorMap m{static_cast<int>(chw.size(1)), static_cast<int>(chw.size(2)), static_cast<int>(chw.size(0)), {}};
    m.data.assign(hwc.data_ptr<float>(), hwc.data_ptr<float>() + hwc.numel());
    return m;
  }
  /// The planner on the same descriptors: pick = the anchor, places = every kit pixel, the
  /// object patch of the blob (radius 3, stride 1), the kit window the whole image.
  planning::MatchResult Plan(std::vector<planning::Candidate>& places) const {
    nn::KitDescriptorSet set;
    set.window.centre = Eigen::Vector2d(S / 2.0, S / 2.0);
    set.window.size = S;
    for (int k = 0; k < K; ++k) set.rotations.push_back(Map(kits[k]));
    cv::Mat regions = cv::Mat::zeros(H, H, CV_32SC1);
    for (const auto& p : pixels) regions.at<int32_t>(p.x(), p.y()) = 1;
    const std::vector<planning::Candidate> picks = {{pixels[0], 1.f}};
    for (int r = 0; r < S; ++r)
      for (int c = 0; c < S; ++c) places.push_back({{r, c}, 1.f});
    return planning::MatchCandidates(Map(object), set, picks, places, planning::ObjectPatch(picks, regions, 3, 1));
  }
  /// The kit cell (k * S * S + r * S + c) that the planner's place j reads at rotation k.
  static int64_t CellOf(const planning::Candidate& place, int k) {
    const Eigen::Vector2d u = RotatePoint(place.pixel.cast<double>() + Eigen::Vector2d(0.5, 0.5), RotationAngle(k, K), S, S);
    return k * S * S + static_cast<int64_t>(std::floor(u.x())) * S + static_cast<int64_t>(std::floor(u.y()));
  }
};

double CellDistance(int64_t a, int64_t b, int64_t S) {
  if (a / (S * S) != b / (S * S)) return std::numeric_limits<double>::infinity();
  return std::hypot(static_cast<double>((a % (S * S)) / S - (b % (S * S)) / S), static_cast<double>(a % S - b % S));
}

TEST(WrongWinners, AreThePlannersChoiceWhenItChoosesWrong) {
  // The wrong cell holds the object exactly, the true one with noise: the planner picks the wrong
  // one, and the first mined winner is that cell, with the planner's own distance.
  const MinedPair pair(0.5, 0.0);
  std::vector<planning::Candidate> places;
  const planning::MatchResult m = pair.Plan(places);
  ASSERT_GE(m.place, 0);
  const int64_t chosen = MinedPair::CellOf(places[m.place], m.rotation);
  ASSERT_EQ(chosen, pair.wrong);
  const PlacementScores scores = PlacementScoresOf(pair.object, pair.pixels, pair.kits, 3, 1);
  const std::vector<int64_t> winners = WrongWinners(scores, {{pair.truth, 1.0}}, 2, 3);
  ASSERT_EQ(winners.size(), 3u);
  EXPECT_EQ(winners[0], chosen);
  EXPECT_NEAR(scores.mean_sq[winners[0]].item<double>(), m.distance, 1e-4);
  // Distinct modes in increasing score, none near the truth.
  for (size_t i = 0; i < winners.size(); ++i) {
    EXPECT_GE(CellDistance(winners[i], pair.truth, MinedPair::S), 2.0);
    for (size_t j = 0; j < i; ++j) {
      EXPECT_GE(CellDistance(winners[i], winners[j], MinedPair::S), 2.0);
      EXPECT_LE(scores.mean_sq[winners[j]].item<double>(), scores.mean_sq[winners[i]].item<double>());
    }
  }
}

TEST(WrongWinners, AreThePlannersBestChoiceAwayFromTheTruthWhenItChoosesRight) {
  // The truth exact, the wrong cell with a little noise: the planner is right, and the mined
  // winner is its best choice among the places at least two pixels from the truth.
  const MinedPair pair(0.0, 0.3);
  std::vector<planning::Candidate> places;
  const planning::MatchResult m = pair.Plan(places);
  ASSERT_EQ(MinedPair::CellOf(places[m.place], m.rotation), pair.truth);
  double best = std::numeric_limits<double>::infinity();
  int64_t best_cell = -1;
  for (int k = 0; k < MinedPair::K; ++k)
    for (size_t j = 0; j < places.size(); ++j) {
      const int64_t cell = MinedPair::CellOf(places[j], k);
      if (CellDistance(cell, pair.truth, MinedPair::S) >= 2 && m.distances[k](0, static_cast<Eigen::Index>(j)) < best) {
        best = m.distances[k](0, static_cast<Eigen::Index>(j));
        best_cell = cell;
      }
    }
  ASSERT_EQ(best_cell, pair.wrong);
  const PlacementScores scores = PlacementScoresOf(pair.object, pair.pixels, pair.kits, 3, 1);
  const std::vector<int64_t> winners = WrongWinners(scores, {{pair.truth, 1.0}}, 2, 1);
  ASSERT_EQ(winners.size(), 1u);
  EXPECT_EQ(winners[0], best_cell);
  EXPECT_NEAR(scores.mean_sq[winners[0]].item<double>(), best, 1e-4);
  // A target of zero weight excludes nothing; none asked, none given.
  EXPECT_EQ(WrongWinners(scores, {{pair.truth, 0.0}}, 2, 1), std::vector<int64_t>{pair.truth});
  EXPECT_TRUE(WrongWinners(scores, {{pair.truth, 1.0}}, 2, 0).empty());
}

}  // namespace
TEST(PlacementScores, SeveralAnchorsAtOnceScoreAndBackpropagateAsEachAlone) {
  // Training scores a pair's anchors in one convolution (one kernel and one mask each): the same
  // scores and gradients as one anchor at a time, none mixed with another's pixels.
  torch::manual_seed(3);
  const int d = 4, S = 12;
  const torch::Tensor object0 = torch::randn({d, 14, 14}), kits0 = torch::randn({3, d, S, S});
  std::vector<Eigen::Vector2i> first = {{5, 5}}, second = {{8, 9}};
  for (int r = 3; r <= 9; ++r)
    for (int c = 4; c <= 10; ++c) (r % 2 ? first : second).emplace_back(r, c);
  auto run = [&](bool together) {
    const torch::Tensor object = object0.clone().requires_grad_(), kits = kits0.clone().requires_grad_();
    std::vector<torch::Tensor> scores;
    if (together) {
      for (const PlacementScores& s : PlacementScoresOf(object, {first, second}, kits, 4, 2)) scores.push_back(s.mean_sq);
    } else {
      scores = {PlacementScoresOf(object, first, kits, 4, 2).mean_sq, PlacementScoresOf(object, second, kits, 4, 2).mean_sq};
    }
    (scores[0].pow(2).sum() + 3 * scores[1].sum()).backward();
    return std::tuple{scores[0].detach(), scores[1].detach(), object.grad(), kits.grad()};
  };
  const auto [a0, a1, ao, ak] = run(true);
  const auto [b0, b1, bo, bk] = run(false);
  EXPECT_TRUE(torch::allclose(a0, b0, 1e-4, 1e-4));
  EXPECT_TRUE(torch::allclose(a1, b1, 1e-4, 1e-4));
  EXPECT_FALSE(torch::allclose(a0, a1, 1e-2, 1e-2));  // two anchors, two score maps
  EXPECT_TRUE(torch::allclose(ao, bo, 1e-3, 1e-3));
  EXPECT_TRUE(torch::allclose(ak, bk, 1e-3, 1e-3));
  const std::vector<PlacementScores> both = PlacementScoresOf(object0, {first, second}, kits0, 4, 2);
  EXPECT_EQ(both[0].offsets, PlacementScoresOf(object0, first, kits0, 4, 2).offsets);
  EXPECT_EQ(both[1].offsets, PlacementScoresOf(object0, second, kits0, 4, 2).offsets);
}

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
