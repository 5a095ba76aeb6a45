#include "form2fit/perception/heightmap_shadows.h"

#include <algorithm>
#include <cmath>

#include <opencv2/imgproc.hpp>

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

ShadowEnds::ShadowEnds(const cv::Mat& height, const cv::Mat& lit, const Eigen::Vector2d& first_cell_W, double cell,
                       const Eigen::Vector3d& viewpoint_W, double reach)
    : height_(height), lit_(lit), cell_(cell), viewpoint_z_(viewpoint_W.z()) {
  if (height.type() != CV_32FC1) throw InputError("shadow ends: heights must be CV_32FC1");
  if (lit.type() != CV_8UC1 || lit.size() != height.size()) throw InputError("shadow ends: lit must be CV_8UC1 of the heights' size");
  if (!(cell > 0)) throw InputError("shadow ends: the cell edge must be positive");
  if (!(reach >= 0)) throw InputError("shadow ends: the reach must not be negative");
  foot_cells_ = (viewpoint_W.head<2>() - first_cell_W) / cell;
  // Half-cell steps no further than the reach; the epsilon keeps a reach of whole steps whole.
  reach_steps_ = static_cast<int>(std::min(reach / (cell / 2) + 1e-9, 1e6));
  const int lit_cells = height.empty() ? 0 : cv::countNonZero(lit);
  if (lit_cells == 0) return;
  any_lit_ = true;
  cv::minMaxLoc(height, &lowest_, nullptr, nullptr, nullptr, lit);
  // The skips pay for their distance transform only where most cells are unseen; a camera's
  // frame sees most, and its shadows' walks are short.
  if (lit_cells >= static_cast<int>(lit.total() / 2)) return;
  cv::Mat unlit;
  cv::compare(lit, 0, unlit, cv::CMP_EQ);
  cv::distanceTransform(unlit, to_lit_, cv::DIST_C, cv::DIST_MASK_3);
}

namespace {
// How far (cells, along a row or column) two points' nearest cells can be further apart than the
// points: half a cell for each rounding.
constexpr double kRoundings = 1.0;
}  // namespace

std::optional<std::pair<cv::Point, int>> ShadowEnds::FirstLit(int r, int c, const Eigen::Vector2d& step_cells, int max_steps) const {
  const int rows = lit_.rows, cols = lit_.cols;
  const double step = step_cells.norm();
  for (int k = 1; k <= max_steps;) {
    // Rounded to the nearest cell; a point half a cell before the first row or column is off
    // the grid.
    const double x = c + k * step_cells.x() + 0.5, y = r + k * step_cells.y() + 0.5;
    if (x < 0 || y < 0) return std::nullopt;
    const int qc = static_cast<int>(x), qr = static_cast<int>(y);
    if (qc >= cols || qr >= rows) return std::nullopt;
    if ((qc != c || qr != r) && lit_.ptr<uchar>(qr)[qc]) return std::pair{cv::Point(qc, qr), k};
    // No lit cell lies within to_lit rows or columns of this one. A point j steps on rounds to
    // a cell at most j * step + 1 rows or columns from this one, so points closer than that are
    // unlit too and are skipped (the walk's result is the same).
    if (to_lit_.empty()) {
      ++k;
      continue;
    }
    const double clear = to_lit_.ptr<float>(qr)[qc] - kRoundings;
    k += std::max(1, static_cast<int>(clear / step));
  }
  return std::nullopt;
}

std::optional<cv::Point> ShadowEnds::At(int r, int c) const {
  const Eigen::Vector2d away = Eigen::Vector2d(c, r) - foot_cells_;
  const double run_cells = away.norm(), step = cell_ / 2;
  if (!any_lit_ || run_cells < 0.5) return std::nullopt;
  const Eigen::Vector2d half_step = away / run_cells * 0.5;  // half a cell away from the viewpoint, in cells
  const auto near = FirstLit(r, c, -half_step, reach_steps_);
  if (!near) return std::nullopt;
  const double h_near = height_.at<float>(near->first);
  // No lit cell is lower than the occluder with the viewpoint above it: no shadow ends here.
  if (!(h_near > lowest_) || !(viewpoint_z_ > lowest_)) return std::nullopt;
  // A far cell s metres on ends the shadow only if s <= g (run + s) + step, g = (h_near - h_far) /
  // (z - h_far) (below), and g is largest for the lowest far cell: walk no further than that.
  int far_steps = reach_steps_;
  const double run = run_cells * cell_;
  if (h_near < viewpoint_z_) {
    const double g = (h_near - lowest_) / (viewpoint_z_ - lowest_);
    if (g < 1) far_steps = static_cast<int>(std::min<double>(far_steps, std::ceil((g * run + step) / (1 - g) / step) + 1));
  }
  const auto far = FirstLit(r, c, half_step, far_steps);
  if (!far) return std::nullopt;
  const double h_far = height_.at<float>(far->first);
  const double rise = viewpoint_z_ - h_far;
  if (!(h_near > h_far) || !(rise > 0)) return std::nullopt;
  // The line from the viewpoint over the near cell's edge meets the far surface this far short
  // of the far cell; cells further from it than that (and half a cell) are the near surface's
  // own edge, unread (sensors drop readings at steps).
  const double far_distance = far->second * step;
  const double shadow = (h_near - h_far) * (run + far_distance) / rise;
  if (far_distance > shadow + step) return std::nullopt;
  return far->first;
}

}  // namespace form2fit::perception
