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

}  // namespace form2fit::nn
