#include "form2fit/planning/planner.h"

#include <cmath>
#include <random>

#include <gtest/gtest.h>

#include "form2fit/nn/inputs.h"
#include "form2fit/nn/options.h"
#include "form2fit/planning/test/random_descriptors.h"

namespace form2fit::planning {
namespace {

using testing::RandomMap;

void Set(nn::DescriptorMap& m, int r, int c, const float* v) { std::copy(v, v + m.dim, m.data.begin() + (static_cast<size_t>(r) * m.cols + c) * m.dim); }

TEST(Planner, TheMatchingPairAndRotationWin) {
  std::mt19937 gen(4);
  const int rows = 24, cols = 16, dim = 8, R = 20, S = 20;
  const nn::DescriptorMap object = RandomMap(rows, cols, dim, gen);
  nn::KitDescriptorSet kit;
  kit.window.centre = {12, 9};  // a window of the kit half centred off the half's centre
  kit.window.size = S;
  for (int k = 0; k < R; ++k) kit.rotations.push_back(RandomMap(S, S, dim, gen));
  std::vector<Candidate> picks, places;
  for (int i = 0; i < 10; ++i) picks.push_back({Eigen::Vector2i(2 + i, 3 + i % 5), 0.9f});
  for (int j = 0; j < 12; ++j) places.push_back({Eigen::Vector2i(8 + j % 6, 5 + j / 6), 0.8f});
  // The object pixel of pick 7 appears in rotation 13's image where place 4 moved.
  const int k_true = 13, i_true = 7, j_true = 4;
  const Eigen::Vector2d u =
      nn::RotatePoint(kit.window.ToWindow(places[j_true].pixel.cast<double>() + Eigen::Vector2d(0.5, 0.5)), nn::RotationAngle(k_true, R), S, S);
  Set(kit.rotations[k_true], static_cast<int>(std::floor(u.x())), static_cast<int>(std::floor(u.y())), object.at(picks[i_true].pixel.x(), picks[i_true].pixel.y()));
  const MatchResult m = MatchCandidates(object, kit, picks, places);
  EXPECT_EQ(m.pick, i_true);
  EXPECT_EQ(m.place, j_true);
  EXPECT_EQ(m.rotation, k_true);
  EXPECT_NEAR(m.distance, 0.0, 1e-3);
}

TEST(Planner, VectorisedDistancesEqualThePairByPairDefinition) {
  std::mt19937 gen(9);
  const int rows = 20, cols = 14, dim = 5, R = 4, S = 18;
  const nn::DescriptorMap object = RandomMap(rows, cols, dim, gen);
  nn::KitDescriptorSet kit;
  kit.window.centre = {10, 6};
  kit.window.size = S;
  for (int k = 0; k < R; ++k) kit.rotations.push_back(RandomMap(S, S, dim, gen));
  std::vector<Candidate> picks = {{{1, 1}, 1}, {{5, 7}, 1}, {{19, 13}, 1}}, places = {{{0, 0}, 1}, {{10, 7}, 1}, {{19, 0}, 1}};
  const MatchResult m = MatchCandidates(object, kit, picks, places);
  for (int k = 0; k < R; ++k)
    for (size_t i = 0; i < picks.size(); ++i)
      for (size_t j = 0; j < places.size(); ++j) {
        const Eigen::Vector2d u =
            nn::RotatePoint(kit.window.ToWindow(places[j].pixel.cast<double>() + Eigen::Vector2d(0.5, 0.5)), nn::RotationAngle(k, R), S, S);
        const int r = static_cast<int>(std::floor(u.x())), c = static_cast<int>(std::floor(u.y()));
        const float got = m.distances[k](static_cast<Eigen::Index>(i), static_cast<Eigen::Index>(j));
        if (r < 0 || r >= S || c < 0 || c >= S) {
          EXPECT_TRUE(std::isinf(got));
          continue;
        }
        double d2 = 0;
        for (int x = 0; x < dim; ++x) {
          const double diff = object.at(picks[i].pixel.x(), picks[i].pixel.y())[x] - kit.rotations[k].at(r, c)[x];
          d2 += diff * diff;
        }
        EXPECT_NEAR(got, std::sqrt(d2), 1e-4) << k << " " << i << " " << j;
      }
}

TEST(Planner, CandidatesFollowTheThresholdTopKAndMask) {
  cv::Mat logits(4, 4, CV_32FC1, cv::Scalar(-20.0f));  // probability ~0
  logits.at<float>(1, 1) = 5;                            // ~0.993
  logits.at<float>(2, 3) = 0;                            // 0.5: above 10% of the max
  logits.at<float>(3, 0) = -3;                           // 0.047: below
  PlannerOptions o;
  auto c = SelectCandidates(logits, o, cv::Mat());
  ASSERT_EQ(c.size(), 2u);
  EXPECT_EQ(c[0].pixel, Eigen::Vector2i(1, 1));
  EXPECT_EQ(c[1].pixel, Eigen::Vector2i(2, 3));
  o.top_k = 3;
  c = SelectCandidates(logits, o, cv::Mat());
  ASSERT_EQ(c.size(), 3u);
  EXPECT_EQ(c[2].pixel, Eigen::Vector2i(3, 0));
  cv::Mat mask = cv::Mat::ones(4, 4, CV_8UC1);
  mask.at<uint8_t>(1, 1) = 0;
  o.top_k = 0;
  c = SelectCandidates(logits, o, mask);
  ASSERT_FALSE(c.empty());
  EXPECT_EQ(c[0].pixel, Eigen::Vector2i(2, 3));
  // An explicit k (the picks' own) overrides the options' rule.
  c = SelectCandidates(logits, o, cv::Mat(), 1);
  ASSERT_EQ(c.size(), 1u);
  EXPECT_EQ(c[0].pixel, Eigen::Vector2i(1, 1));
}

TEST(Planner, ConfidentMapsAreRankedByLogitNotBySaturatedProbability) {
  cv::Mat logits(1, 4, CV_32FC1, cv::Scalar(-20.0f));
  logits.at<float>(0, 0) = 25;  // both read 1.0f as probabilities
  logits.at<float>(0, 2) = 40;
  PlannerOptions o;
  const auto c = SelectCandidates(logits, o, cv::Mat(), 1);
  ASSERT_EQ(c.size(), 1u);
  EXPECT_EQ(c[0].pixel, Eigen::Vector2i(0, 2));
}

TEST(Planner, FlatPicksAreOnFlatTopsAwayFromEdgesAndRidges) {
  // A 40 x 40 mm box (20 mm tall) and a 4 mm wide ridge (20 mm tall) on the table, 2 mm cells,
  // network pixels of 2 cells: a cup of 6 mm radius seals on the box's middle only.
  perception::Heightmap half;
  half.gray = cv::Mat::zeros(60, 60, CV_8UC1);
  half.height = cv::Mat::zeros(60, 60, CV_32FC1);
  half.height(cv::Rect(10, 10, 20, 20)).setTo(0.02);
  half.height(cv::Rect(44, 5, 2, 50)).setTo(0.02);
  const cv::Mat flat = FlatPickPixels(half, 2, 0.002, 0.006, 0.0015, 0.003);
  ASSERT_EQ(flat.rows, 30);
  EXPECT_EQ(flat.at<uint8_t>(10, 10), 255);  // cell (21, 21): the box's middle
  EXPECT_EQ(flat.at<uint8_t>(5, 10), 0);     // cell (11, 21): one cell inside the box's edge
  EXPECT_EQ(flat.at<uint8_t>(15, 22), 0);    // cell (31, 45): on the ridge
  EXPECT_EQ(flat.at<uint8_t>(25, 5), 0);     // the table
  // The flat cells are the box shrunk by the cup: 2 mm cells, 6 mm radius, 3 cells each side.
  EXPECT_EQ(cv::countNonZero(flat), 7 * 7);
}

}  // namespace
}  // namespace form2fit::planning
