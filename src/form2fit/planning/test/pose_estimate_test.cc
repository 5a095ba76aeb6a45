#include "form2fit/planning/pose_estimate.h"

#include <cmath>
#include <random>

#include <gtest/gtest.h>

#include "form2fit/common/error.h"
#include "form2fit/nn/inputs.h"
#include "form2fit/nn/options.h"
#include "form2fit/planning/test/random_descriptors.h"

namespace form2fit::planning {
namespace {

using testing::RandomMap;

constexpr int kDs = 2, kDim = 8, kRotations = 20, kWindow = 100;
const Eigen::Vector2i kHoleCorner(80, 40), kHoleSize(8, 5);

// An 8 x 5 pixel object (network pixels) in the object half that looks like an 8 x 5 hole in the
// kit half turned a quarter counter-clockwise; every descriptor random until planted.
struct PoseScene {
  geometry::Workspace ws;
  std::mt19937 gen{11};
  nn::DescriptorMap object;
  nn::KitDescriptorSet kit;
  cv::Mat object_mask, hole_mask;
  perception::Heightmap full;
  std::vector<std::pair<Eigen::Vector2i, Eigen::Vector2i>> pairs;  // (object px, hole px)

  PoseScene() {
    const int half = ws.half_cols();
    object = RandomMap(ws.rows() / kDs, (ws.cols() - half) / kDs, kDim, gen);
    kit.window.centre = {90, 58};
    kit.window.size = kWindow;
    for (int k = 0; k < kRotations; ++k) kit.rotations.push_back(RandomMap(kWindow, kWindow, kDim, gen));
    object_mask = cv::Mat::zeros(ws.rows(), ws.cols() - half, CV_8UC1);
    hole_mask = cv::Mat::zeros(ws.rows(), half, CV_8UC1);
    const Eigen::Vector2i object_centre(100, 60);
    for (int dr = 0; dr < kHoleSize.x(); ++dr)
      for (int dc = 0; dc < kHoleSize.y(); ++dc) {
        const Eigen::Vector2i h = kHoleCorner + Eigen::Vector2i(dr, dc);
        // The object looks like the hole turned a quarter counter-clockwise in (x = col, y = row):
        // (x, y) -> (-y, x).
        const Eigen::Vector2i o = object_centre + Eigen::Vector2i(dc, -dr);
        pairs.emplace_back(o, h);
        hole_mask(cv::Rect(h.y() * kDs, h.x() * kDs, kDs, kDs)).setTo(255);
        object_mask(cv::Rect(o.y() * kDs, o.x() * kDs, kDs, kDs)).setTo(255);
      }
    full.gray = cv::Mat::zeros(ws.rows(), ws.cols(), CV_8UC1);
    full.height = cv::Mat::zeros(ws.rows(), ws.cols(), CV_32FC1);
    // The hole's floor lies 12 mm up; the object rests on the table.
    full.height(cv::Rect(0, 0, half, ws.rows())).setTo(0.012f, hole_mask);
  }

  // Rotation k's descriptor at where hole pixel h lands in its image.
  float* KitAt(int k, const Eigen::Vector2i& h) {
    const Eigen::Vector2d u =
        nn::RotatePoint(kit.window.ToWindow(h.cast<double>() + Eigen::Vector2d(0.5, 0.5)), nn::RotationAngle(k, kRotations), kWindow, kWindow);
    return kit.rotations[k].data.data() + (static_cast<size_t>(std::floor(u.x())) * kWindow + static_cast<size_t>(std::floor(u.y()))) * kDim;
  }

  // Object pixel o's descriptor, plus Gaussian noise of `sigma` per component, copied to `dst`.
  void Plant(const Eigen::Vector2i& o, float* dst, float sigma) {
    std::normal_distribution<float> noise(0, 1);
    for (int i = 0; i < kDim; ++i) dst[i] = object.at(o.x(), o.y())[i] + sigma * noise(gen);
  }

  PoseEstimate Estimate(RotationConsensus rule, bool sub_bin_turn = true) const {
    PoseEstimateOptions options;
    options.consensus = rule;
    options.sub_bin_turn = sub_bin_turn;
    return EstimatePose(object, kit, object_mask, hole_mask, full, ws, kDs, options);
  }
};

// The hole pixel that takes h's place when the object goes in the other way round: h reflected
// through the hole's centre.
Eigen::Vector2i HalfTurned(const Eigen::Vector2i& h) { return 2 * kHoleCorner + kHoleSize - Eigen::Vector2i(1, 1) - h; }

// The object's descriptors planted at the quarter turn (rotation 5) exactly; the fit on the bin
// (without the turn between bins, which the random neighbours would move a little).
TEST(EstimatePose, FindsThePlantedRotationAndTransform) {
  const int k_true = 5;
  PoseScene s;
  for (const auto& [o, h] : s.pairs) s.Plant(o, s.KitAt(k_true, h), 0);
  const PoseEstimate e = s.Estimate(RotationConsensus::kDistanceThenVotes, false);
  ASSERT_TRUE(e.valid);
  EXPECT_EQ(e.rotation, k_true);
  EXPECT_EQ(e.rotation_offset, 0);
  EXPECT_EQ(s.Estimate(RotationConsensus::kTranslationVotes, false).rotation, k_true);
  EXPECT_EQ(e.matches, 40);
  EXPECT_EQ(e.fit.inliers, 40);
  // Object -> kit is the planner's theta: minus the kit rotation.
  EXPECT_NEAR(geometry::WrapAngle(e.fit.angle + nn::RotationAngle(k_true, kRotations)), 0, 1e-6);
  EXPECT_NEAR(e.dz, 0.012, 1e-6);
  const int half = s.ws.half_cols();
  for (const auto& [o, h] : s.pairs) {
    const Eigen::Vector2d o_W = s.ws.CellCenter(o.x() * kDs + 0.5, o.y() * kDs + 0.5 + half);
    const Eigen::Vector2d h_W = s.ws.CellCenter(h.x() * kDs + 0.5, h.y() * kDs + 0.5);
    EXPECT_LT((e.fit.Apply(o_W) - h_W).norm(), 1e-6);
    const Eigen::Vector3d moved = e.change * Eigen::Vector3d(o_W.x(), o_W.y(), 0.0);
    EXPECT_LT((moved - Eigen::Vector3d(h_W.x(), h_W.y(), 0.012)).norm(), 1e-6);
  }
}

// A lemon's case: at the half turn every match agrees on one shift, at the right turn all but a
// few do, but the right turn's descriptors are the nearer. The mean distance decides which way
// round; the vote alone takes the half turn.
TEST(EstimatePose, TheNearerDescriptorsDecideTheWayRoundWhereTheVotesCannot) {
  const int k_true = 5, k_half = 15;
  PoseScene s;
  for (size_t i = 0; i < s.pairs.size(); ++i) {
    const auto& [o, h] = s.pairs[i];
    if (i % 10 != 0) s.Plant(o, s.KitAt(k_true, h), 0);  // 36 of 40 exact; 4 left random
    s.Plant(o, s.KitAt(k_half, HalfTurned(h)), 0.4f);     // all 40, a little off
  }
  const PoseEstimate e = s.Estimate(RotationConsensus::kDistanceThenVotes, false);
  // The premise: the half turn has more votes and farther descriptors.
  ASSERT_GT(e.rotation_votes[k_half], e.rotation_votes[k_true]);
  ASSERT_LT(e.rotation_cost[k_true], e.rotation_cost[k_half]);
  ASSERT_TRUE(e.valid);
  EXPECT_EQ(e.rotation, k_true);
  // Within a degree (the four unplanted pixels' matches may fall among RANSAC's inliers).
  EXPECT_NEAR(geometry::WrapAngle(e.fit.angle + nn::RotationAngle(k_true, kRotations)), 0, 0.02);
  EXPECT_EQ(s.Estimate(RotationConsensus::kTranslationVotes, false).rotation, k_half);
}

// An elongated box one bin off: the neighbouring rotation's descriptors are nearer (here exact,
// but each at a random place, so its matches scatter), the planted rotation's agree on one shift.
// The vote among the nearest rotation and its neighbours gives the bin.
TEST(EstimatePose, TheVoteAmongNeighbouringRotationsGivesTheBin) {
  const int k_true = 5, k_next = 6;
  PoseScene s;
  for (const auto& [o, h] : s.pairs) s.Plant(o, s.KitAt(k_true, h), 0.4f);
  // Rotation 6's image of each hole pixel gets some other object pixel's exact descriptor: its
  // matches are perfect and point every which way.
  for (size_t i = 0; i < s.pairs.size(); ++i) {
    const Eigen::Vector2i& o = s.pairs[(i * 17 + 3) % s.pairs.size()].first;
    s.Plant(o, s.KitAt(k_next, s.pairs[i].second), 0);
  }
  const PoseEstimate e = s.Estimate(RotationConsensus::kDistanceThenVotes, false);
  ASSERT_LT(e.rotation_cost[k_next], e.rotation_cost[k_true]);
  ASSERT_GT(e.rotation_votes[k_true], e.rotation_votes[k_next]);
  ASSERT_TRUE(e.valid);
  EXPECT_EQ(e.rotation, k_true);
}

// An object between two bins: its descriptors exact at rotation 5 and close at rotation 6 (4 at
// random). The turn goes part of the way to 6, and the turned fit still takes the object's pixels
// onto the hole's on average.
TEST(EstimatePose, TurnsTowardsTheNearerNeighbouringBin) {
  const int k_true = 5, k_next = 6;
  PoseScene s;
  for (const auto& [o, h] : s.pairs) {
    s.Plant(o, s.KitAt(k_true, h), 0);
    s.Plant(o, s.KitAt(k_next, h), 0.3f);
  }
  const PoseEstimate e = s.Estimate(RotationConsensus::kDistanceThenVotes);
  ASSERT_TRUE(e.valid);
  ASSERT_EQ(e.rotation, k_true);
  EXPECT_GT(e.rotation_offset, 0.1);
  EXPECT_LE(e.rotation_offset, 0.5);
  EXPECT_DOUBLE_EQ(e.rotation_offset, SubBinTurn(e.rotation_cost, e.rotation_votes, k_true));
  EXPECT_NEAR(geometry::WrapAngle(e.fit.angle + nn::RotationAngle(k_true, kRotations) + e.rotation_offset * 2 * M_PI / kRotations), 0, 1e-9);
  const int half = s.ws.half_cols();
  Eigen::Vector2d moved = Eigen::Vector2d::Zero(), hole = Eigen::Vector2d::Zero();
  for (const auto& [o, h] : s.pairs) {
    moved += e.fit.Apply(s.ws.CellCenter(o.x() * kDs + 0.5, o.y() * kDs + 0.5 + half));
    hole += s.ws.CellCenter(h.x() * kDs + 0.5, h.y() * kDs + 0.5);
  }
  EXPECT_LT((moved - hole).norm() / static_cast<double>(s.pairs.size()), 1e-9);
  // Without the turn between bins the fit stays on rotation 5's angle.
  const PoseEstimate on_bin = s.Estimate(RotationConsensus::kDistanceThenVotes, false);
  EXPECT_NEAR(geometry::WrapAngle(on_bin.fit.angle + nn::RotationAngle(k_true, kRotations)), 0, 1e-6);
}

// The turn between bins from the three rotations' figures: a parabola's vertex through the mean
// distances and one through the votes, averaged; cyclic at the ends.
TEST(EstimatePose, SubBinTurnAveragesTheDistancesAndTheVotesParabolas) {
  // Distances on (k - 5.3)^2: the vertex 0.3 past rotation 5. Votes flat there: no vertex.
  std::vector<double> cost(kRotations, 10.0);
  for (int k = 4; k <= 6; ++k) cost[static_cast<size_t>(k)] = (k - 5.3) * (k - 5.3);
  std::vector<int> votes(kRotations, 40);
  EXPECT_NEAR(SubBinTurn(cost, votes, 5), 0.5 * 0.3, 1e-12);
  // Votes 30, 40, 36 at 4, 5, 6: vertex 0.5 * (-30 + 36) / (-30 + 80 - 36) = 3 / 14.
  votes[4] = 30;
  votes[6] = 36;
  EXPECT_NEAR(SubBinTurn(cost, votes, 5), 0.5 * (0.3 + 3.0 / 14), 1e-12);
  // Rotation 0's neighbours are the last rotation and 1.
  std::vector<double> wrap(kRotations, 10.0);
  wrap[kRotations - 1] = 1.0;
  wrap[0] = 0.0;
  wrap[1] = 3.0;
  EXPECT_NEAR(SubBinTurn(wrap, std::vector<int>(kRotations, 40), 0), 0.5 * (0.5 * (1.0 - 3.0) / 4.0), 1e-12);
  EXPECT_EQ(SubBinTurn({1.0, 0.0}, {1, 2}, 0), 0);
}

TEST(EstimatePose, EmptyMasksGiveNoEstimateAndWrongSizesAreErrors) {
  const geometry::Workspace ws;
  const int ds = 2;
  std::mt19937 gen(1);
  const nn::DescriptorMap object = RandomMap(ws.rows() / ds, (ws.cols() - ws.half_cols()) / ds, 4, gen);
  nn::KitDescriptorSet kit;
  kit.window.size = 20;
  kit.rotations.push_back(RandomMap(20, 20, 4, gen));
  perception::Heightmap full;
  full.gray = cv::Mat::zeros(ws.rows(), ws.cols(), CV_8UC1);
  full.height = cv::Mat::zeros(ws.rows(), ws.cols(), CV_32FC1);
  const cv::Mat om = cv::Mat::zeros(ws.rows(), ws.cols() - ws.half_cols(), CV_8UC1), hm = cv::Mat::zeros(ws.rows(), ws.half_cols(), CV_8UC1);
  EXPECT_FALSE(EstimatePose(object, kit, om, hm, full, ws, ds).valid);
  EXPECT_THROW(EstimatePose(object, kit, cv::Mat::zeros(10, 10, CV_8UC1), hm, full, ws, ds), InputError);
}

}  // namespace
}  // namespace form2fit::planning
