#include "form2fit/perception/change_mask.h"

#include <fmt/format.h>
#include <opencv2/imgproc.hpp>

#include "form2fit/common/error.h"

namespace form2fit::perception {

cv::Mat ChangeMask(const Heightmap& before, const Heightmap& after, Change change, const ChangeMaskOptions& options,
                   const std::optional<Eigen::Vector2i>& seed_rc) {
  if (before.height.size() != after.height.size() || before.height.type() != CV_32FC1 || after.height.type() != CV_32FC1)
    throw InputError(fmt::format("ChangeMask: heightmaps differ: {}x{} vs {}x{} (both must be 32-bit float)", before.height.rows,
                                 before.height.cols, after.height.rows, after.height.cols));
  if (!(options.min_height_change > 0))
    throw InputError(fmt::format("ChangeMask: min_height_change: must be > 0, got {}", options.min_height_change));
  cv::Mat diff = change == Change::kRemoved ? before.height - after.height : after.height - before.height;
  cv::Mat mask = diff >= options.min_height_change;  // CV_8U, 0 or 255
  if (options.open_radius > 0) {
    const cv::Mat k = cv::getStructuringElement(cv::MORPH_RECT, {2 * options.open_radius + 1, 2 * options.open_radius + 1});
    cv::morphologyEx(mask, mask, cv::MORPH_OPEN, k);
  }
  if (options.close_radius > 0) {
    const cv::Mat k = cv::getStructuringElement(cv::MORPH_RECT, {2 * options.close_radius + 1, 2 * options.close_radius + 1});
    cv::morphologyEx(mask, mask, cv::MORPH_CLOSE, k);
  }
  if (!seed_rc) return mask;
  cv::Mat components;
  const int n = cv::connectedComponents(mask, components, 8, CV_32S);
  int keep = 0;
  const int r0 = seed_rc->x(), c0 = seed_rc->y();
  if (r0 >= 0 && r0 < mask.rows && c0 >= 0 && c0 < mask.cols) keep = components.at<int32_t>(r0, c0);
  if (keep == 0) {
    // Off the mask (a suction point on an edge, a rounding): the largest piece near the seed.
    std::vector<int> area(n, 0);
    for (int r = 0; r < components.rows; ++r)
      for (int c = 0; c < components.cols; ++c) ++area[components.at<int32_t>(r, c)];
    const int s = options.seed_search_radius;
    for (int r = std::max(0, r0 - s); r <= std::min(mask.rows - 1, r0 + s); ++r)
      for (int c = std::max(0, c0 - s); c <= std::min(mask.cols - 1, c0 + s); ++c) {
        const int label = components.at<int32_t>(r, c);
        if (label != 0 && (keep == 0 || area[label] > area[keep])) keep = label;
      }
  }
  if (keep == 0) return cv::Mat::zeros(mask.size(), CV_8UC1);
  return components == keep;
}

double MaskIoU(const cv::Mat& a, const cv::Mat& b) {
  if (a.size() != b.size()) throw InputError(fmt::format("MaskIoU: sizes differ: {}x{} vs {}x{}", a.rows, a.cols, b.rows, b.cols));
  const cv::Mat in_a = a != 0, in_b = b != 0;
  const int inter = cv::countNonZero(in_a & in_b), uni = cv::countNonZero(in_a | in_b);
  return uni == 0 ? 1.0 : double(inter) / uni;
}

}  // namespace form2fit::perception
