#include "form2fit/perception/heightmap_cues.h"

#include <algorithm>
#include <cmath>
#include <limits>

#include <opencv2/imgproc.hpp>

#include "form2fit/common/statistics.h"

namespace form2fit::perception {
namespace {

/// The width (cells) of the kit's outermost band, on which its top is read.
constexpr int kTopBandCells = 3;

}  // namespace

double KitTopHeight(const Heightmap& kit) {
  const cv::Mat raised = kit.height > kKitMinHeight;
  // The kit's outer silhouette (holes filled), then its outermost band of cells.
  std::vector<std::vector<cv::Point>> contours;
  cv::findContours(raised.clone(), contours, cv::RETR_EXTERNAL, cv::CHAIN_APPROX_NONE);
  if (contours.empty()) return std::numeric_limits<double>::quiet_NaN();
  cv::Mat silhouette = cv::Mat::zeros(raised.size(), CV_8UC1), inner;
  cv::drawContours(silhouette, contours, -1, cv::Scalar(255), cv::FILLED);
  cv::erode(silhouette, inner, cv::Mat(), cv::Point(-1, -1), kTopBandCells);
  const cv::Mat band = silhouette & ~inner & raised;
  std::vector<double> heights;
  for (int r = 0; r < band.rows; ++r)
    for (int c = 0; c < band.cols; ++c)
      if (band.at<uint8_t>(r, c)) heights.push_back(kit.height.at<float>(r, c));
  if (heights.empty()) return std::numeric_limits<double>::quiet_NaN();
  return Median(heights);
}

cv::Mat RecessedCells(const Heightmap& kit, double recess) {
  const double top = KitTopHeight(kit);
  if (!std::isfinite(top)) return cv::Mat(kit.rows(), kit.cols(), CV_8UC1, cv::Scalar(255));
  return kit.height < top - recess;
}

cv::Mat FlatCells(const cv::Mat& height, double radius, double pixel_size, double flatness, double min_height) {
  const int r = std::max(1, static_cast<int>(std::lround(radius / pixel_size)));
  const cv::Mat disc = cv::getStructuringElement(cv::MORPH_ELLIPSE, cv::Size(2 * r + 1, 2 * r + 1));
  cv::Mat highest, lowest;
  cv::dilate(height, highest, disc);
  cv::erode(height, lowest, disc);
  return ((highest - lowest) <= flatness) & (lowest > min_height);
}

cv::Mat RaisedRegions(const cv::Mat& height, double min_height) {
  cv::Mat labels;
  cv::connectedComponents(height > min_height, labels, 8, CV_32S);
  return labels;
}

cv::Mat RaisedRegionAt(const cv::Mat& height, int row, int col, double min_height) {
  if (row < 0 || row >= height.rows || col < 0 || col >= height.cols) return {};
  const cv::Mat labels = RaisedRegions(height, min_height);
  const int label = labels.at<int32_t>(row, col);
  if (label == 0) return {};
  return labels == label;
}

std::vector<Eigen::Vector2d> FootprintOf(const cv::Mat& mask, const geometry::Workspace& ws, int col0) {
  std::vector<Eigen::Vector2d> out;
  for (int r = 0; r < mask.rows; ++r)
    for (int c = 0; c < mask.cols; ++c)
      if (mask.at<uint8_t>(r, c)) out.push_back(ws.CellCenter(r, c + col0));
  return out;
}

}  // namespace form2fit::perception
