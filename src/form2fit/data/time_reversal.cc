#include "form2fit/data/time_reversal.h"

#include <cmath>

#include <fmt/format.h>

#include "form2fit/common/error.h"

namespace form2fit::data {

Eigen::Vector2d MapKitToObject(const Eigen::Vector2d& kit_rc, const Eigen::Vector2d& p_rc, const Eigen::Vector2d& q_rc, double theta) {
  // Rotate in (col, row) = (x, y) order, where the turn is counter-clockwise.
  const Eigen::Vector2d d(kit_rc.y() - p_rc.y(), kit_rc.x() - p_rc.x());
  const Eigen::Vector2d r = Eigen::Rotation2Dd(theta) * d;
  return Eigen::Vector2d(q_rc.x() + r.y(), q_rc.y() + r.x());
}

StepLabels TimeReversalLabels(const DisassemblyStep& step, const geometry::Workspace& ws, const perception::ChangeMaskOptions& options) {
  const int rows = ws.rows(), half = ws.half_cols();
  for (const auto* hm : {&step.before, &step.after})
    if (hm->rows() != rows || hm->cols() != ws.cols())
      throw InputError(fmt::format("time reversal: heightmap is {}x{}, the workspace grid {}x{}", hm->rows(), hm->cols(), rows, ws.cols()));
  auto in = [&](const Eigen::Vector2d& rc, int c0, int c1) { return rc.x() >= 0 && rc.x() < rows && rc.y() >= c0 && rc.y() < c1; };
  if (!in(step.p_rc, 0, half)) throw InputError(fmt::format("time reversal: pick ({}, {}) is not in the kit half", step.p_rc.x(), step.p_rc.y()));
  if (!in(step.q_rc, half, ws.cols()))
    throw InputError(fmt::format("time reversal: place ({}, {}) is not in the object half", step.q_rc.x(), step.q_rc.y()));

  StepLabels labels;
  labels.theta = step.theta;
  labels.suction_kit.push_back({step.p_rc, true});
  for (const auto& f : step.failed_rc) labels.suction_kit.push_back({f, false});
  labels.suction_object = {Eigen::Vector2d(step.q_rc.x(), step.q_rc.y() - half), true};
  labels.place = {step.p_rc, true};

  const Eigen::Vector2i p_cell(int(std::floor(step.p_rc.x())), int(std::floor(step.p_rc.y())));
  const Eigen::Vector2i q_cell(int(std::floor(step.q_rc.x())), int(std::floor(step.q_rc.y())));
  const cv::Mat removed = perception::ChangeMask(step.before, step.after, perception::Change::kRemoved, options, p_cell);
  const cv::Mat added = perception::ChangeMask(step.before, step.after, perception::Change::kAdded, options, q_cell);
  labels.hole_mask = removed.colRange(0, half).clone();
  labels.object_mask = added.colRange(half, ws.cols()).clone();

  for (int r = 0; r < rows; ++r)
    for (int c = 0; c < half; ++c) {
      if (!labels.hole_mask.at<uint8_t>(r, c)) continue;
      // Continuous coordinates as Workspace::CellOf: cell (r, c) spans [r, r + 1) x [c, c + 1).
      const Eigen::Vector2d o = MapKitToObject(Eigen::Vector2d(r + 0.5, c + 0.5), step.p_rc, step.q_rc, step.theta);
      // Keep pairs whose object end is on the (image-difference) object mask: the hole mask's rim
      // cells, only partly covered by the object, would otherwise map just off it.
      const int orow = int(std::floor(o.x())), ocol = int(std::floor(o.y())) - half;
      if (orow < 0 || orow >= rows || ocol < 0 || ocol >= labels.object_mask.cols || !labels.object_mask.at<uint8_t>(orow, ocol)) continue;
      labels.correspondences.push_back({Eigen::Vector2i(r, c), Eigen::Vector2d(o.x(), o.y() - half)});
    }
  return labels;
}

}  // namespace form2fit::data
