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

// Descriptors in which an 8 x 5 pixel object, turned by a quarter turn, matches a hole in the
// kit stream's rotation 5 (90 degrees); every other descriptor is random.
TEST(EstimatePose, FindsThePlantedRotationAndTransform) {
  const geometry::Workspace ws;
  const int ds = 2, dim = 8, R = 20, S = 100, k_true = 5;
  const int half = ws.half_cols(), rows_n = ws.rows() / ds, obj_cols_n = (ws.cols() - half) / ds;
  std::mt19937 gen(11);
  const nn::DescriptorMap object = RandomMap(rows_n, obj_cols_n, dim, gen);
  nn::KitDescriptorSet kit;
  kit.window.centre = {90, 58};
  kit.window.size = S;
  for (int k = 0; k < R; ++k) kit.rotations.push_back(RandomMap(S, S, dim, gen));
  cv::Mat object_mask = cv::Mat::zeros(ws.rows(), ws.cols() - half, CV_8UC1), hole_mask = cv::Mat::zeros(ws.rows(), half, CV_8UC1);
  const Eigen::Vector2i hole_corner(80, 40), object_centre(100, 60);
  std::vector<std::pair<Eigen::Vector2i, Eigen::Vector2i>> pairs;  // (object px, hole px)
  for (int dr = 0; dr < 8; ++dr)
    for (int dc = 0; dc < 5; ++dc) {
      const Eigen::Vector2i h = hole_corner + Eigen::Vector2i(dr, dc);
      // The object looks like the hole turned a quarter counter-clockwise in (x = col, y = row):
      // (x, y) -> (-y, x).
      const Eigen::Vector2i o = object_centre + Eigen::Vector2i(dc, -dr);
      pairs.emplace_back(o, h);
      hole_mask(cv::Rect(h.y() * ds, h.x() * ds, ds, ds)).setTo(255);
      object_mask(cv::Rect(o.y() * ds, o.x() * ds, ds, ds)).setTo(255);
      const Eigen::Vector2d u =
          nn::RotatePoint(kit.window.ToWindow(h.cast<double>() + Eigen::Vector2d(0.5, 0.5)), nn::RotationAngle(k_true, R), S, S);
      float* dst = kit.rotations[k_true].data.data() + (static_cast<size_t>(std::floor(u.x())) * S + static_cast<size_t>(std::floor(u.y()))) * dim;
      std::copy(object.at(o.x(), o.y()), object.at(o.x(), o.y()) + dim, dst);
    }
  perception::Heightmap full;
  full.gray = cv::Mat::zeros(ws.rows(), ws.cols(), CV_8UC1);
  full.height = cv::Mat::zeros(ws.rows(), ws.cols(), CV_32FC1);
  // The hole's floor lies 12 mm up; the object rests on the table.
  full.height(cv::Rect(0, 0, half, ws.rows())).setTo(0.012f, hole_mask);
  const PoseEstimate e = EstimatePose(object, kit, object_mask, hole_mask, full, ws, ds);
  ASSERT_TRUE(e.valid);
  EXPECT_EQ(e.rotation, k_true);
  EXPECT_EQ(e.matches, 40);
  EXPECT_EQ(e.fit.inliers, 40);
  // Object -> kit is the planner's theta: minus the kit rotation.
  EXPECT_NEAR(geometry::WrapAngle(e.fit.angle + nn::RotationAngle(k_true, R)), 0, 1e-6);
  EXPECT_NEAR(e.dz, 0.012, 1e-6);
  for (const auto& [o, h] : pairs) {
    const Eigen::Vector2d o_W = ws.CellCenter(o.x() * ds + 0.5, o.y() * ds + 0.5 + half);
    const Eigen::Vector2d h_W = ws.CellCenter(h.x() * ds + 0.5, h.y() * ds + 0.5);
    EXPECT_LT((e.fit.Apply(o_W) - h_W).norm(), 1e-6);
    const Eigen::Vector3d moved = e.change * Eigen::Vector3d(o_W.x(), o_W.y(), 0.0);
    EXPECT_LT((moved - Eigen::Vector3d(h_W.x(), h_W.y(), 0.012)).norm(), 1e-6);
  }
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
