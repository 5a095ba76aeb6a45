#include "form2fit/perception/heightmap_shadows.h"

#include <cmath>

#include "form2fit/common/error.h"

namespace form2fit::perception {

Eigen::Vector3d SecondViewpoint(const geometry::RigidTransform& X_WC, double baseline) { return X_WC * Eigen::Vector3d(baseline, 0, 0); }

cv::Mat HeightmapShadows(const cv::Mat& height, const Eigen::Vector2d& first_cell_W, double cell, const Eigen::Vector3d& viewpoint_W,
                         double tolerance) {
  if (height.type() != CV_32FC1) throw InputError("heightmap shadows: heights must be CV_32FC1");
  if (!(cell > 0)) throw InputError("heightmap shadows: the cell edge must be positive");
  cv::Mat shadow(height.size(), CV_8UC1, cv::Scalar(0));
  if (height.empty()) return shadow;
  double highest = 0;
  cv::minMaxLoc(height, nullptr, &highest);
  const double step = cell / 2;
  for (int r = 0; r < height.rows; ++r) {
    const float* row = height.ptr<float>(r);
    uchar* out = shadow.ptr<uchar>(r);
    for (int c = 0; c < height.cols; ++c) {
      const double h = row[c];
      const Eigen::Vector2d p = first_cell_W + Eigen::Vector2d(c, r) * cell;
      const Eigen::Vector2d to = viewpoint_W.head<2>() - p;
      const double run = to.norm(), rise = viewpoint_W.z() - h;
      if (run < step || rise <= 0) continue;  // under the viewpoint, or above it: nothing between
      const Eigen::Vector2d u = to / run;
      const double slope = rise / run;  // the line's climb per metre along the table
      // Beyond this distance the line is above every cell (and the tolerance).
      const double reach = std::min(run, (highest - h - tolerance) / slope);
      for (double s = step; s <= reach; s += step) {
        const Eigen::Vector2d q = p + u * s;
        const long qc = std::lround((q.x() - first_cell_W.x()) / cell), qr = std::lround((q.y() - first_cell_W.y()) / cell);
        if (qc < 0 || qr < 0 || qc >= height.cols || qr >= height.rows) break;
        if (height.at<float>(static_cast<int>(qr), static_cast<int>(qc)) > h + slope * s + tolerance) {
          out[c] = 255;
          break;
        }
      }
    }
  }
  return shadow;
}

std::optional<cv::Point> ShadowEnd(const cv::Mat& height, const cv::Mat& lit, int r, int c, const Eigen::Vector2d& first_cell_W,
                                   double cell, const Eigen::Vector3d& viewpoint_W, double reach) {
  const Eigen::Vector2d p = first_cell_W + Eigen::Vector2d(c, r) * cell;
  const Eigen::Vector2d away = p - viewpoint_W.head<2>();
  const double run = away.norm(), step = cell / 2;
  if (run < step) return std::nullopt;
  const Eigen::Vector2d u = away / run;
  const cv::Rect grid(0, 0, lit.cols, lit.rows);
  const cv::Point here(c, r);
  // The first lit cell from (r, c) along +-u within reach, and its distance.
  const auto first_lit = [&](double sign) -> std::optional<std::pair<cv::Point, double>> {
    for (double s = step; s <= reach; s += step) {
      const Eigen::Vector2d q = p + sign * u * s;
      const cv::Point at(static_cast<int>(std::lround((q.x() - first_cell_W.x()) / cell)),
                         static_cast<int>(std::lround((q.y() - first_cell_W.y()) / cell)));
      if (!grid.contains(at)) return std::nullopt;
      if (at != here && lit.at<uchar>(at)) return std::pair{at, s};
    }
    return std::nullopt;
  };
  const auto far = first_lit(1);
  if (!far) return std::nullopt;
  const auto near = first_lit(-1);
  if (!near) return std::nullopt;
  const double h_far = height.at<float>(far->first), h_near = height.at<float>(near->first);
  const double rise = viewpoint_W.z() - h_far;
  if (!(h_near > h_far) || !(rise > 0)) return std::nullopt;
  // The line from the viewpoint over the near cell's edge meets the far surface this far short
  // of the far cell; cells further from it than that (and half a cell) are the near surface's
  // own edge, unread (sensors drop readings at steps).
  const double shadow = (h_near - h_far) * (run + far->second) / rise;
  if (far->second > shadow + step) return std::nullopt;
  return far->first;
}

}  // namespace form2fit::perception
