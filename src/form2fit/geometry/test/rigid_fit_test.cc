#include "form2fit/geometry/rigid_fit.h"

#include <cmath>
#include <random>

#include <gtest/gtest.h>

#include "form2fit/common/error.h"
#include "form2fit/geometry/transform.h"

namespace form2fit::geometry {
namespace {

TEST(FitRigid2, ExactOnThreePairs) {
  const RigidFit2 truth{true, 0.7, Eigen::Vector2d(0.1, -0.05)};
  std::vector<Eigen::Vector2d> src = {{0, 0}, {0.03, 0.01}, {-0.02, 0.04}}, dst;
  for (const auto& p : src) dst.push_back(truth.Apply(p));
  const RigidFit2 f = FitRigid2(src, dst);
  ASSERT_TRUE(f.valid);
  EXPECT_NEAR(f.angle, 0.7, 1e-12);
  EXPECT_NEAR((f.t - truth.t).norm(), 0, 1e-12);
  EXPECT_NEAR(f.rms, 0, 1e-12);
  EXPECT_FALSE(FitRigid2({{0, 0}}, {{1, 1}}).valid);
}

TEST(FitRigid2AtAngle, TakesTheCentroidsOntoEachOtherAtTheGivenAngle) {
  const RigidFit2 truth{true, 0.7, Eigen::Vector2d(0.1, -0.05)};
  std::vector<Eigen::Vector2d> src = {{0, 0}, {0.03, 0.01}, {-0.02, 0.04}}, dst;
  for (const auto& p : src) dst.push_back(truth.Apply(p));
  // At the true angle, the true transform.
  const RigidFit2 exact = FitRigid2AtAngle(src, dst, 0.7);
  ASSERT_TRUE(exact.valid);
  EXPECT_NEAR((exact.t - truth.t).norm(), 0, 1e-12);
  EXPECT_NEAR(exact.rms, 0, 1e-12);
  EXPECT_EQ(exact.inliers, 3);
  // At another angle, the angle kept and the centroid still landing on the centroid, with a residual.
  const RigidFit2 off = FitRigid2AtAngle(src, dst, 0.9);
  ASSERT_TRUE(off.valid);
  EXPECT_EQ(off.angle, 0.9);
  const Eigen::Vector2d cs = (src[0] + src[1] + src[2]) / 3, cd = (dst[0] + dst[1] + dst[2]) / 3;
  EXPECT_NEAR((off.Apply(cs) - cd).norm(), 0, 1e-12);
  EXPECT_GT(off.rms, 1e-4);
  EXPECT_FALSE(FitRigid2AtAngle({}, {}, 0.1).valid);
}

TEST(InliersOf, ListsThePairsWithinTheThreshold) {
  const RigidFit2 shift{true, 0, Eigen::Vector2d(0.01, 0)};
  const std::vector<Eigen::Vector2d> src = {{0, 0}, {0.1, 0}, {0.2, 0}};
  const std::vector<Eigen::Vector2d> dst = {{0.01, 0.001}, {0.11, 0.004}, {0.21, 0.0029}};
  EXPECT_EQ(InliersOf(shift, src, dst, 0.003), (std::vector<int>{0, 2}));
  EXPECT_EQ(InliersOf(shift, src, dst, 0.0005), std::vector<int>{});
}

TEST(FitRigid2Ransac, RecoversAKnownTransformDespiteFortyPercentOutliers) {
  std::mt19937 gen(3);
  std::uniform_real_distribution<double> u(-0.04, 0.04), far(-0.3, 0.3);
  std::normal_distribution<double> noise(0, 0.0005);
  const RigidFit2 truth{true, -2.2, Eigen::Vector2d(-0.25, 0.08)};
  std::vector<Eigen::Vector2d> src, dst;
  for (int i = 0; i < 200; ++i) {
    const Eigen::Vector2d p(u(gen), u(gen));
    src.push_back(p);
    dst.push_back(i % 5 < 2 ? Eigen::Vector2d(far(gen), far(gen)) : truth.Apply(p) + Eigen::Vector2d(noise(gen), noise(gen)));
  }
  RansacOptions opt;
  opt.inlier_threshold = 0.003;
  const RigidFit2 f = FitRigid2Ransac(src, dst, opt);
  ASSERT_TRUE(f.valid);
  EXPECT_NEAR(WrapAngle(f.angle - truth.angle), 0, 0.01);
  EXPECT_LT((f.t - truth.t).norm(), 0.001);
  EXPECT_NEAR(f.inliers, 120, 3);
  // Least squares alone is pulled far off by the outliers.
  EXPECT_GT(std::abs(WrapAngle(FitRigid2(src, dst).angle - truth.angle)) + (FitRigid2(src, dst).t - truth.t).norm(), 0.05);
  EXPECT_THROW(FitRigid2Ransac(src, {}, opt), InputError);
}

TEST(FitRigid2Ransac, PureNoiseHasNoConsensus) {
  std::mt19937 gen(5);
  std::uniform_real_distribution<double> u(-0.3, 0.3);
  std::vector<Eigen::Vector2d> src, dst;
  for (int i = 0; i < 50; ++i) src.emplace_back(u(gen), u(gen)), dst.emplace_back(u(gen), u(gen));
  RansacOptions opt;
  opt.inlier_threshold = 0.002;
  opt.min_inliers = 8;
  EXPECT_FALSE(FitRigid2Ransac(src, dst, opt).valid);
}

}  // namespace
}  // namespace form2fit::geometry
