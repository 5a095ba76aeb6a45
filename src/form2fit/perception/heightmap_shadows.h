#pragma once
/// Shadows of a triangulating depth sensor cast on a heightmap. A structured-light scanner (or
/// an active-stereo pair) reads depth only where its projector (or second camera) sees the
/// surface too: the floor beside a wall on the projector's side stays dark (sensor_profile.h,
/// MarkShadows in the camera's image). Turning a captured heightmap, as the trainers' augmentation
/// does, turns those shadows with the kit, to sides the fixed sensor never darkens, and leaves
/// the sides it does darken lit. HeightmapShadows finds, on any heightmap, the cells a viewpoint
/// cannot see, so that a turned heightmap can be given the shadows its new pose would have.
/// No simulator here: it needs only the heights and where the viewpoint is.

#include <optional>

#include <Eigen/Core>
#include <opencv2/core.hpp>

#include "form2fit/geometry/transform.h"

namespace form2fit::perception {

/// How far (metres) a surface must rise above the line of sight before it hides what lies
/// behind it: above the sensor's noise and a bilinear resampling's half step.
inline constexpr double kHeightmapShadowTolerance = 2e-3;

/// Where a sensor with `baseline` (SensorProfile::baseline) has its second viewpoint: `baseline`
/// metres along the camera's +x axis from the camera at X_WC.
Eigen::Vector3d SecondViewpoint(const geometry::RigidTransform& X_WC, double baseline);

/// The cells of `height` (CV_32FC1, metres above the table; rows along +y and columns along +x
/// of W, cell (r, c) centred at first_cell_W + (c, r) * cell) whose surface point a viewpoint at
/// `viewpoint_W` cannot see: the straight line from the point to the viewpoint passes below another
/// cell's surface by more than `tolerance`. The line is followed in half-cell steps until it is
/// above the highest cell or leaves the grid. CV_8UC1, 255 where shadowed.
/// @throws InputError unless height is CV_32FC1 and cell > 0.
cv::Mat HeightmapShadows(const cv::Mat& height, const Eigen::Vector2d& first_cell_W, double cell, const Eigen::Vector3d& viewpoint_W,
                         double tolerance = kHeightmapShadowTolerance);

/// Where the shadows a viewpoint casts on a grid end. For cell (r, c), At() gives the first cell
/// that `lit` marks (CV_8UC1, nonzero) going in half-cell steps from (r, c) straight away from
/// the viewpoint's foot on the table, no further than `reach` metres. A shadow falls on its
/// occluder's far side from the viewpoint, so that cell is where the hidden surface comes back
/// into the light: on a cavity's floor, the floor. Only where (r, c) lies in the shadow that the
/// first lit cell towards the viewpoint (the occluder, higher than the far cell) casts on the far
/// cell's level: unseen cells between the occluder and where that shadow begins are the
/// occluder's own edge with its reading dropped (sensors drop readings at steps). nullopt
/// otherwise, or if (r, c) is under the viewpoint. `height` (CV_32FC1, metres) holds the lit
/// cells' heights; the grid is HeightmapShadows's. Both images' data are shared, not copied
/// (cv::Mat headers): they must not change while this is used.
///
/// The walk away from the viewpoint stops as soon as no lit cell further on could end a shadow
/// over (r, c): from the occluder's height and the lowest lit cell, the longest shadow it can
/// cast. On a flat stretch that is a step or two, so a sparse grid (a small camera image on a
/// fine grid: most cells unseen) costs little more than a dense one. Both walks skip, in one
/// step, the stretch that the distance to the nearest lit cell shows to be unlit, when most cells
/// are unlit, so a grid that is mostly unseen costs a few steps a cell, not the reach.
class ShadowEnds {
 public:
  /// @throws InputError unless height is CV_32FC1, lit CV_8UC1 of its size, cell > 0 and reach >= 0.
  ShadowEnds(const cv::Mat& height, const cv::Mat& lit, const Eigen::Vector2d& first_cell_W, double cell,
             const Eigen::Vector3d& viewpoint_W, double reach);
  std::optional<cv::Point> At(int r, int c) const;

 private:
  /// The first lit cell other than (r, c) at (c, r) + k * step_cells for k = 1 .. max_steps, and
  /// its k; nullopt if none, or the walk leaves the grid first.
  std::optional<std::pair<cv::Point, int>> FirstLit(int r, int c, const Eigen::Vector2d& step_cells, int max_steps) const;

  cv::Mat height_, lit_;
  Eigen::Vector2d foot_cells_;  ///< the viewpoint's foot on the table, in cells (x: columns, y: rows)
  double cell_, viewpoint_z_;
  int reach_steps_;  ///< half-cell steps within the reach
  bool any_lit_ = false;
  double lowest_ = 0;  ///< the lowest lit cell's height
  cv::Mat to_lit_;     ///< CV_32FC1: each cell's chessboard distance (cells) to the nearest lit cell; empty if most are lit
};

}  // namespace form2fit::perception
