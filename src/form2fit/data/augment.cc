#include "form2fit/data/augment.h"

#include <cmath>

#include <fmt/format.h>
#include <opencv2/imgproc.hpp>

#include "form2fit/common/error.h"

namespace form2fit::data {

namespace {

/// The affine map of AugmentKitHalf in OpenCV pixel coordinates (x = col, y = row, pixel centres
/// at integers), i.e. our continuous coordinates minus 0.5.
cv::Mat KitHalfAffine(const geometry::Workspace& ws, double angle, const Eigen::Vector2d& shift_rc) {
  const double ca = std::cos(angle), sa = std::sin(angle);
  const double cx = ws.half_cols() / 2.0, cy = ws.rows() / 2.0;
  // Ours: u' = R (u - centre) + centre + shift, in (x, y). OpenCV: v = u - h, h = (0.5, 0.5).
  const double tx = cx - (ca * cx - sa * cy) + shift_rc.y(), ty = cy - (sa * cx + ca * cy) + shift_rc.x();
  const double h = 0.5;
  cv::Mat m = (cv::Mat_<double>(2, 3) << ca, -sa, tx + (ca * h - sa * h) - h, sa, ca, ty + (sa * h + ca * h) - h);
  return m;
}

cv::Mat WarpKitHalf(const cv::Mat& full_or_half, int half, const cv::Mat& affine, int interpolation, double border) {
  const cv::Mat src = full_or_half.colRange(0, half);
  cv::Mat dst;
  cv::warpAffine(src, dst, affine, src.size(), interpolation, cv::BORDER_CONSTANT, cv::Scalar(border));
  if (full_or_half.cols == half) return dst;
  cv::Mat out = full_or_half.clone();
  dst.copyTo(out.colRange(0, half));
  return out;
}

}  // namespace

Eigen::Vector2d AugmentKitPoint(const Eigen::Vector2d& rc, const geometry::Workspace& ws, double angle, const Eigen::Vector2d& shift_rc) {
  const double ca = std::cos(angle), sa = std::sin(angle);
  const double cx = ws.half_cols() / 2.0, cy = ws.rows() / 2.0;
  const double dx = rc.y() - cx, dy = rc.x() - cy;
  return Eigen::Vector2d(sa * dx + ca * dy + cy + shift_rc.x(), ca * dx - sa * dy + cx + shift_rc.y());
}

StepSample AugmentKitHalf(const StepSample& sample, const geometry::Workspace& ws, double angle, const Eigen::Vector2d& shift_rc) {
  const int rows = ws.rows(), half = ws.half_cols();
  for (const auto* hm : {&sample.record.step.before, &sample.record.step.after})
    if (hm->rows() != rows || hm->cols() != ws.cols() || hm->height.size() != hm->gray.size())
      throw InputError(fmt::format("AugmentKitHalf: heightmap is {}x{}, the workspace grid {}x{}", hm->rows(), hm->cols(), rows, ws.cols()));
  if (sample.labels.hole_mask.rows != rows || sample.labels.hole_mask.cols != half)
    throw InputError(fmt::format("AugmentKitHalf: hole mask is {}x{}, the kit half {}x{}", sample.labels.hole_mask.rows,
                                 sample.labels.hole_mask.cols, rows, half));
  auto in_kit = [&](const Eigen::Vector2d& rc) { return rc.x() >= 0 && rc.x() < rows && rc.y() >= 0 && rc.y() < half; };
  const Eigen::Vector2d p = AugmentKitPoint(sample.record.step.p_rc, ws, angle, shift_rc);
  if (!in_kit(p))
    throw InputError(fmt::format("AugmentKitHalf: angle {} rad and shift ({}, {}) move the pick ({}, {}) out of the kit half to ({}, {})", angle,
                                 shift_rc.x(), shift_rc.y(), sample.record.step.p_rc.x(), sample.record.step.p_rc.y(), p.x(), p.y()));

  StepSample out = sample;
  const cv::Mat affine = KitHalfAffine(ws, angle, shift_rc);
  // Nearest neighbour for everything: heights stay values that were observed (linear blending
  // would invent intermediate heights at every edge and move the 4 mm change threshold), and the
  // heights, gray and masks are resampled by the same cell map, so the augmented hole mask is
  // still the image difference of the augmented heightmaps. 90-degree turns with whole-cell
  // shifts are exact.
  for (auto* hm : {&out.record.step.before, &out.record.step.after}) {
    hm->gray = WarpKitHalf(hm->gray, half, affine, cv::INTER_NEAREST, 0);
    hm->height = WarpKitHalf(hm->height, half, affine, cv::INTER_NEAREST, 0);
  }
  out.labels.hole_mask = WarpKitHalf(sample.labels.hole_mask, half, affine, cv::INTER_NEAREST, 0);
  for (cv::Mat* truth : {&out.record.truth.labels_before, &out.record.truth.labels_after}) {
    if (truth->empty()) continue;
    cv::Mat f;
    truth->convertTo(f, CV_32FC1);  // object indices are exact in float
    WarpKitHalf(f, half, affine, cv::INTER_NEAREST, -1).convertTo(*truth, CV_32SC1);
  }

  // Points: p moves (suction and place labels), failed attempts move or are dropped.
  out.record.step.p_rc = p;
  out.record.step.failed_rc.clear();
  for (const auto& f : sample.record.step.failed_rc) {
    const Eigen::Vector2d g = AugmentKitPoint(f, ws, angle, shift_rc);
    if (in_kit(g)) out.record.step.failed_rc.push_back(g);
  }
  out.labels.suction_kit.clear();
  for (const auto& l : sample.labels.suction_kit) {
    const Eigen::Vector2d g = AugmentKitPoint(l.rc, ws, angle, shift_rc);
    if (in_kit(g)) out.labels.suction_kit.push_back({g, l.positive});
  }
  out.labels.place.rc = p;
  // p_W moves with p (columns along +x, rows along +y of W); its height stays.
  const Eigen::Vector2d moved = (p - sample.record.step.p_rc) * ws.pixel_size();
  out.record.p_W = sample.record.p_W + Eigen::Vector3d(moved.y(), moved.x(), 0);

  // The kit half turned by angle: the object's turn from kit to object half is theta - angle
  // about the moved p, so each augmented hole cell maps where its pre-image did.
  const double theta = sample.labels.theta - angle;
  out.record.step.theta = theta;
  out.labels.theta = theta;
  out.labels.correspondences =
      Correspondences(out.labels.hole_mask, out.labels.object_mask, p, sample.record.step.q_rc, theta, half);
  return out;
}

}  // namespace form2fit::data
