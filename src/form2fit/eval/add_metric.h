#pragma once
/// The ADD metric of the paper's Table I (Hinterstoisser et al. 2012): the mean distance between
/// an object's model points under an estimated and under the true pose, and the area under the
/// accuracy-threshold curve up to 10 cm (unnormalised, so a perfect score is 0.1).

#include <vector>

#include <Eigen/Core>

#include "form2fit/geometry/transform.h"
#include "form2fit/kits/kit_model.h"

namespace form2fit::eval {

/// The paper's largest ADD threshold, metres.
inline constexpr double kAddMaxThreshold = 0.10;

/// Model points of an object in its frame O: the vertices of its convex collision pieces (the
/// mesh or extruded outline the simulator uses), duplicates removed.
std::vector<Eigen::Vector3d> ModelPoints(const kits::ObjectModel& object);

/// Mean || X_est p - X_true p || over the points (metres). With a rotational symmetry of order n
/// (> 1) about the object's z axis, the smallest ADD over the n equivalent true poses
/// X_true * Rz(2 pi i / n); order 0 (continuous) takes 36 of them. Order 1: plain ADD.
double AddError(const std::vector<Eigen::Vector3d>& points_O, const geometry::RigidTransform& X_est,
                const geometry::RigidTransform& X_true, int symmetry = 1);

/// Fraction of errors below each threshold (failed estimates are +inf).
std::vector<double> AccuracyCurve(const std::vector<double>& errors, const std::vector<double>& thresholds);

/// Area under the accuracy-threshold curve from 0 to max_threshold: exactly the mean of
/// max(0, max_threshold - error) (0 for failures), so 0.1 when every error is 0.
double AreaUnderCurve(const std::vector<double>& errors, double max_threshold = kAddMaxThreshold);

}  // namespace form2fit::eval
