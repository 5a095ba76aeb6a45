#pragma once
/// Rigid transforms in the plane fitted to paired points: least squares (2D Kabsch) and RANSAC
/// over two-point samples. Form2Fit's pose estimate (planning/pose_estimate.h) and the ORB
/// baseline (eval/orb_pose.h) share them.

#include <cstdint>
#include <vector>

#include <Eigen/Core>

namespace form2fit::geometry {

/// dst = R(angle) src + t in the plane.
struct RigidFit2 {
  bool valid = false;
  double angle = 0;  ///< radians, counter-clockwise.
  Eigen::Vector2d t = Eigen::Vector2d::Zero();
  int inliers = 0;
  double rms = 0;  ///< root-mean-square residual over the inliers.
  Eigen::Vector2d Apply(const Eigen::Vector2d& p) const;
};

struct RansacOptions {
  int iterations = 400;
  double inlier_threshold = 0.006;  ///< residual (same unit as the points) below which a pair is an inlier.
  int min_inliers = 3;
  uint64_t seed = 0;
};

/// The least-squares rigid transform of paired points (2D Kabsch); invalid with fewer than 2 pairs.
RigidFit2 FitRigid2(const std::vector<Eigen::Vector2d>& src, const std::vector<Eigen::Vector2d>& dst);

/// The least-squares rigid transform of paired points with its angle given: the translation takes
/// the centroid of `src` onto that of `dst` (FitRigid2 is this at its own angle); invalid without
/// a pair. `inliers` counts every pair.
RigidFit2 FitRigid2AtAngle(const std::vector<Eigen::Vector2d>& src, const std::vector<Eigen::Vector2d>& dst, double angle);

/// The indices of the pairs that `fit` takes within `threshold` of their partner.
std::vector<int> InliersOf(const RigidFit2& fit, const std::vector<Eigen::Vector2d>& src, const std::vector<Eigen::Vector2d>& dst, double threshold);

/// RANSAC over two-point samples (pairs closer together than the threshold are skipped), the
/// largest inlier set refit by least squares and its inliers recounted. Invalid when fewer than
/// min_inliers agree. Deterministic for a seed. @throws InputError if the sizes differ.
RigidFit2 FitRigid2Ransac(const std::vector<Eigen::Vector2d>& src, const std::vector<Eigen::Vector2d>& dst, const RansacOptions& options);

}  // namespace form2fit::geometry
