#include "form2fit/geometry/rigid_fit.h"

#include <algorithm>
#include <cmath>
#include <random>

#include <Eigen/Geometry>
#include <fmt/format.h>

#include "form2fit/common/error.h"
#include "form2fit/common/random.h"

namespace form2fit::geometry {

Eigen::Vector2d RigidFit2::Apply(const Eigen::Vector2d& p) const { return Eigen::Rotation2Dd(angle) * p + t; }

RigidFit2 FitRigid2(const std::vector<Eigen::Vector2d>& src, const std::vector<Eigen::Vector2d>& dst) {
  RigidFit2 fit;
  const size_t n = std::min(src.size(), dst.size());
  if (n < 2) return fit;
  Eigen::Vector2d ms = Eigen::Vector2d::Zero(), md = Eigen::Vector2d::Zero();
  for (size_t i = 0; i < n; ++i) ms += src[i], md += dst[i];
  ms /= double(n);
  md /= double(n);
  // The angle maximising sum dst' . R src' (centred): atan2 of the summed cross and dot products.
  double dot = 0, cross = 0;
  for (size_t i = 0; i < n; ++i) {
    const Eigen::Vector2d a = src[i] - ms, b = dst[i] - md;
    dot += a.dot(b);
    cross += a.x() * b.y() - a.y() * b.x();
  }
  if (dot == 0 && cross == 0) return fit;  // all points coincide
  return FitRigid2AtAngle(src, dst, std::atan2(cross, dot));
}

RigidFit2 FitRigid2AtAngle(const std::vector<Eigen::Vector2d>& src, const std::vector<Eigen::Vector2d>& dst, double angle) {
  RigidFit2 fit;
  const size_t n = std::min(src.size(), dst.size());
  if (n == 0) return fit;
  Eigen::Vector2d ms = Eigen::Vector2d::Zero(), md = Eigen::Vector2d::Zero();
  for (size_t i = 0; i < n; ++i) ms += src[i], md += dst[i];
  ms /= double(n);
  md /= double(n);
  fit.valid = true;
  fit.angle = angle;
  fit.t = md - Eigen::Rotation2Dd(angle) * ms;
  double ss = 0;
  for (size_t i = 0; i < n; ++i) ss += (fit.Apply(src[i]) - dst[i]).squaredNorm();
  fit.inliers = static_cast<int>(n);
  fit.rms = std::sqrt(ss / double(n));
  return fit;
}

std::vector<int> InliersOf(const RigidFit2& fit, const std::vector<Eigen::Vector2d>& src, const std::vector<Eigen::Vector2d>& dst, double threshold) {
  std::vector<int> which;
  const double th2 = threshold * threshold;
  const size_t n = std::min(src.size(), dst.size());
  for (size_t i = 0; i < n; ++i)
    if ((fit.Apply(src[i]) - dst[i]).squaredNorm() < th2) which.push_back(static_cast<int>(i));
  return which;
}

RigidFit2 FitRigid2Ransac(const std::vector<Eigen::Vector2d>& src, const std::vector<Eigen::Vector2d>& dst, const RansacOptions& options) {
  if (src.size() != dst.size())
    throw InputError(fmt::format("FitRigid2Ransac: {} source points but {} destination points", src.size(), dst.size()));
  RigidFit2 out;
  const int n = static_cast<int>(src.size());
  if (n < 2) return out;
  Rng rng = MakeRng(options.seed, 0x4A45AC);
  std::uniform_int_distribution<int> pick(0, n - 1);
  const double th2 = options.inlier_threshold * options.inlier_threshold;
  // InliersOf's count, without a list per sample.
  auto count_inliers = [&](const RigidFit2& f) {
    int count = 0;
    for (int i = 0; i < n; ++i)
      if ((f.Apply(src[i]) - dst[i]).squaredNorm() < th2) ++count;
    return count;
  };
  RigidFit2 best;
  int best_count = 0;
  for (int it = 0; it < options.iterations; ++it) {
    const int i = pick(rng), j = pick(rng);
    // Two points closer than the threshold fix no angle worth trusting.
    if (i == j || (src[i] - src[j]).norm() < options.inlier_threshold || (dst[i] - dst[j]).norm() < options.inlier_threshold) continue;
    const RigidFit2 f = FitRigid2({src[i], src[j]}, {dst[i], dst[j]});
    if (!f.valid) continue;
    const int count = count_inliers(f);
    if (count > best_count) best_count = count, best = f;
  }
  if (best_count < std::max(2, options.min_inliers)) return out;
  // Refit on the inliers, twice (the refit can gain a few inliers at the rim).
  for (int round = 0; round < 2; ++round) {
    const std::vector<int> which = InliersOf(best, src, dst, options.inlier_threshold);
    std::vector<Eigen::Vector2d> s, d;
    for (int i : which) s.push_back(src[i]), d.push_back(dst[i]);
    const RigidFit2 refit = FitRigid2(s, d);
    if (!refit.valid) break;
    best = refit;
  }
  const std::vector<int> which = InliersOf(best, src, dst, options.inlier_threshold);
  best.inliers = static_cast<int>(which.size());
  if (best.inliers < std::max(2, options.min_inliers)) return out;
  double ss = 0;
  for (int i : which) ss += (best.Apply(src[i]) - dst[i]).squaredNorm();
  best.rms = std::sqrt(ss / best.inliers);
  best.valid = true;
  return best;
}

}  // namespace form2fit::geometry
