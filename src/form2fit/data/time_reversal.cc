#include "form2fit/data/time_reversal.h"

#include <cmath>

#include <fmt/format.h>
#include <opencv2/imgproc.hpp>

#include "form2fit/common/error.h"

namespace form2fit::data {

Eigen::Vector2d MapKitToObject(const Eigen::Vector2d& kit_rc, const Eigen::Vector2d& p_rc, const Eigen::Vector2d& q_rc, double theta) {
  // Rotate in (col, row) = (x, y) order, where the turn is counter-clockwise.
  const Eigen::Vector2d d(kit_rc.y() - p_rc.y(), kit_rc.x() - p_rc.x());
  const Eigen::Vector2d r = Eigen::Rotation2Dd(theta) * d;
  return Eigen::Vector2d(q_rc.x() + r.y(), q_rc.y() + r.x());
}

std::vector<Correspondence> Correspondences(const cv::Mat& hole_mask, const cv::Mat& object_mask, const Eigen::Vector2d& p_rc,
                                            const Eigen::Vector2d& q_rc, double theta, int half) {
  // Start from the hole's interior: under the heightmap's highest-point rule a rim cell the object
  // only partly covered reads as object, and would map just off it.
  cv::Mat interior;
  cv::erode(hole_mask, interior, cv::getStructuringElement(cv::MORPH_CROSS, {3, 3}));
  std::vector<Correspondence> out;
  for (int r = 0; r < interior.rows; ++r)
    for (int c = 0; c < interior.cols; ++c) {
      if (!interior.at<uint8_t>(r, c)) continue;
      // Continuous coordinates as Workspace::CellOf: cell (r, c) spans [r, r + 1) x [c, c + 1).
      const Eigen::Vector2d o = MapKitToObject(Eigen::Vector2d(r + 0.5, c + 0.5), p_rc, q_rc, theta);
      const int orow = int(std::floor(o.x())), ocol = int(std::floor(o.y())) - half;
      if (orow < 0 || orow >= object_mask.rows || ocol < 0 || ocol >= object_mask.cols || !object_mask.at<uint8_t>(orow, ocol)) continue;
      out.push_back({Eigen::Vector2i(r, c), Eigen::Vector2d(o.x(), o.y() - half)});
    }
  return out;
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

  labels.correspondences = Correspondences(labels.hole_mask, labels.object_mask, step.p_rc, step.q_rc, step.theta, half);
  return labels;
}

}  // namespace form2fit::data
