#include "form2fit/eval/add_metric.h"

#include <algorithm>
#include <cmath>
#include <limits>

namespace form2fit::eval {

std::vector<Eigen::Vector3d> ModelPoints(const kits::ObjectModel& object) {
  std::vector<Eigen::Vector3d> out;
  for (const auto& piece : object.pieces)
    for (const auto& p : piece) {
      const bool seen = std::any_of(out.begin(), out.end(), [&](const Eigen::Vector3d& q) { return (q - p).squaredNorm() < 1e-12; });
      if (!seen) out.push_back(p);
    }
  return out;
}

double AddError(const std::vector<Eigen::Vector3d>& points_O, const geometry::RigidTransform& X_est, const geometry::RigidTransform& X_true,
                int symmetry) {
  if (points_O.empty()) return std::numeric_limits<double>::infinity();
  const int n = symmetry == 0 ? 36 : std::max(1, symmetry);
  double best = std::numeric_limits<double>::infinity();
  for (int i = 0; i < n; ++i) {
    const geometry::RigidTransform X = X_true * Eigen::AngleAxisd(2 * M_PI * i / n, Eigen::Vector3d::UnitZ());
    double sum = 0;
    for (const auto& p : points_O) sum += (X_est * p - X * p).norm();
    best = std::min(best, sum / double(points_O.size()));
  }
  return best;
}

std::vector<double> AccuracyCurve(const std::vector<double>& errors, const std::vector<double>& thresholds) {
  std::vector<double> out;
  for (double t : thresholds) {
    const auto below = std::count_if(errors.begin(), errors.end(), [&](double e) { return e < t; });
    out.push_back(errors.empty() ? 0.0 : double(below) / double(errors.size()));
  }
  return out;
}

double AreaUnderCurve(const std::vector<double>& errors, double max_threshold) {
  // integral_0^T (1/N) sum_i [e_i < t] dt = (1/N) sum_i max(0, T - e_i).
  if (errors.empty()) return 0;
  double sum = 0;
  for (double e : errors)
    if (std::isfinite(e)) sum += std::max(0.0, max_threshold - e);
  return sum / double(errors.size());
}

}  // namespace form2fit::eval
