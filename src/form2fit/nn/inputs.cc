#include "form2fit/nn/inputs.h"

#include <cmath>

#include <fmt/format.h>
#include <opencv2/imgproc.hpp>

#include "form2fit/common/error.h"

namespace form2fit::nn {

cv::Mat NetworkInput(const perception::Heightmap& half, int downsample) {
  if (half.gray.empty() || half.height.size() != half.gray.size() || half.gray.type() != CV_8UC1 || half.height.type() != CV_32FC1)
    throw InputError("network input: the heightmap is empty or its gray and height images differ in size or type");
  if (downsample < 1 || half.rows() % downsample != 0 || half.cols() % downsample != 0)
    throw InputError(fmt::format("network input: a {}x{} heightmap cannot be downsampled by {}", half.rows(), half.cols(), downsample));
  if (!cv::checkRange(half.height)) throw InputError("network input: the heightmap holds a NaN or infinite height");
  cv::Mat gray, height;
  half.gray.convertTo(gray, CV_32FC1, 1.0 / 255);
  height = half.height;
  if (downsample > 1) {
    const cv::Size size(half.cols() / downsample, half.rows() / downsample);
    cv::resize(gray, gray, size, 0, 0, cv::INTER_AREA);
    cv::resize(height, height, size, 0, 0, cv::INTER_AREA);
  }
  cv::Mat out;
  cv::merge(std::vector<cv::Mat>{gray, height}, out);
  return out;
}

cv::Mat DownsampleMask(const cv::Mat& mask, int downsample) {
  if (downsample == 1) return mask.clone();
  cv::Mat f, out;
  mask.convertTo(f, CV_32FC1);
  cv::resize(f, f, cv::Size(mask.cols / downsample, mask.rows / downsample), 0, 0, cv::INTER_AREA);
  cv::compare(f, 0, out, cv::CMP_GT);
  return out;
}

Eigen::Vector2d RotatePoint(const Eigen::Vector2d& rc, double angle, int rows, int cols) {
  const double ca = std::cos(angle), sa = std::sin(angle);
  const double cx = cols / 2.0, cy = rows / 2.0;
  const double dx = rc.y() - cx, dy = rc.x() - cy;
  return Eigen::Vector2d(cy + sa * dx + ca * dy, cx + ca * dx - sa * dy);
}

KitWindow FindKitWindow(const cv::Mat& kit_input, bool tight) {
  int r0 = kit_input.rows, r1 = -1, c0 = kit_input.cols, c1 = -1;
  for (int r = 0; r < kit_input.rows; ++r) {
    const cv::Vec2f* row = kit_input.ptr<cv::Vec2f>(r);
    for (int c = 0; c < kit_input.cols; ++c)
      if (row[c][1] > perception::kKitMinHeight) {
        r0 = std::min(r0, r);
        r1 = std::max(r1, r);
        c0 = std::min(c0, c);
        c1 = std::max(c1, c);
      }
  }
  const bool raised = r1 >= 0;
  if (!raised) r0 = 0, r1 = kit_input.rows - 1, c0 = 0, c1 = kit_input.cols - 1;
  KitWindow w;
  // On a pixel corner, so that the (even-sized) window is whole pixels of the half.
  w.centre = Eigen::Vector2d((r0 + r1 + 1) / 2, (c0 + c1 + 1) / 2);
  double span = std::hypot(r1 - r0 + 1, c1 - c0 + 1);
  if (tight && raised) {
    double reach = 0;  // the farthest raised pixel's far corner from the centre
    for (int r = r0; r <= r1; ++r) {
      const cv::Vec2f* row = kit_input.ptr<cv::Vec2f>(r);
      for (int c = c0; c <= c1; ++c)
        if (row[c][1] > perception::kKitMinHeight)
          reach = std::max(reach, std::hypot(std::max(std::abs(r - w.centre.x()), std::abs(r + 1 - w.centre.x())),
                                             std::max(std::abs(c - w.centre.y()), std::abs(c + 1 - w.centre.y()))));
    }
    span = std::min(span, 2 * reach);
  }
  const int side = static_cast<int>(std::ceil(span)) + 2 * kKitWindowMargin;
  w.size = side + (side % 2);
  return w;
}

cv::Mat CropKitWindow(const cv::Mat& kit_input, const KitWindow& w) {
  cv::Mat out = cv::Mat::zeros(w.size, w.size, CV_32FC2);
  // Window pixel (0, 0) is half pixel `origin` (whole: the centre is on a pixel corner).
  const Eigen::Vector2d origin = w.FromWindow(Eigen::Vector2d(0, 0));
  const int orow = static_cast<int>(std::lround(origin.x())), ocol = static_cast<int>(std::lround(origin.y()));
  const cv::Rect src_rect = cv::Rect(ocol, orow, w.size, w.size) & cv::Rect(0, 0, kit_input.cols, kit_input.rows);
  if (src_rect.area() > 0) kit_input(src_rect).copyTo(out(cv::Rect(src_rect.x - ocol, src_rect.y - orow, src_rect.width, src_rect.height)));
  return out;
}

KitWindow ScaledWindow(const KitWindow& window, int factor) {
  KitWindow w;
  w.centre = window.centre * factor;
  w.size = window.size * factor;
  return w;
}

cv::Mat KitWindowImage(const cv::Mat& kit_input, const cv::Mat& kit_cells, const KitWindow& window, int factor) {
  return kit_cells.empty() ? CropKitWindow(kit_input, window) : CropKitWindow(kit_cells, ScaledWindow(window, factor));
}

}  // namespace form2fit::nn
