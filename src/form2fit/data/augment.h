#pragma once
/// The trainers' augmentation of a step read back (dataset_reader.h): the kit half turned and shifted
/// with every kit-half label.

#include <Eigen/Core>

#include "form2fit/data/dataset.h"
#include "form2fit/geometry/workspace.h"

namespace form2fit::data {

/// Where AugmentKitHalf moves the kit-half point `rc` (continuous (row, col)), so that callers can
/// pick transforms that keep the pick point inside the kit half.
Eigen::Vector2d AugmentKitPoint(const Eigen::Vector2d& rc, const geometry::Workspace& workspace, double angle,
                                const Eigen::Vector2d& shift_rc);

/// The paper's augmentation for the trainers: the kit half rotated by `angle` (radians, about the
/// kit half's centre) and shifted by `shift_rc` cells, with every kit-half label (suction and
/// place points, hole mask, correspondence kit ends) transformed the same way. Rotation is
/// counter-clockwise in (x = col, y = row) as in time_reversal.h, about the continuous point
/// (rows / 2, half_cols / 2); heights, gray, masks and truth are resampled nearest-neighbour,
/// empty cells get height 0, gray 0 (truth -1). The turn label becomes theta - angle and p moves
/// (p_W with it), so the correspondences are exactly those TimeReversalLabels gives on the
/// augmented step. Failed suction points that leave the kit half are dropped; the object half is
/// untouched. @throws InputError if p leaves the kit half (check with AugmentKitPoint first).
StepSample AugmentKitHalf(const StepSample& sample, const geometry::Workspace& workspace, double angle, const Eigen::Vector2d& shift_rc);

}  // namespace form2fit::data
