#pragma once
/// Grayscale + height heightmaps (paper, Sec. "Visual Representation"): an RGB-D frame is lifted to
/// a point cloud in W and projected straight down onto the workspace grid; the highest point per
/// cell wins. Cells that no point reached (occlusion, dropout) are filled from their neighbours.
/// No simulator here: the same code runs on captured sensor files.

#include <filesystem>

#include <opencv2/core.hpp>

#include "form2fit/geometry/workspace.h"
#include "form2fit/perception/pinhole_camera.h"

namespace form2fit::perception {

/// How cells that no point reached are filled from the seen cells around them.
enum class HeightmapFill {
  kLowest,   ///< the lowest seen neighbour: occlusion shadows (always behind something taller, on
             ///< the side away from the camera) take the height of the surface they hide.
  kHighest,  ///< the highest seen neighbour: an upper envelope; objects grow into their shadows.
};

struct HeightmapOptions {
  /// Empty cells are filled from seen cells within this many cells (0: no fill).
  int fill_radius = 3;
  /// kLowest keeps objects their true size: with kHighest a 35 mm tall object 0.3 m off the
  /// camera axis grew by its 3-cell shadow and image-difference masks lost ~10% IoU.
  HeightmapFill fill = HeightmapFill::kLowest;
  /// With kLowest and a frame whose sensor has a second viewpoint (RgbdFrame::sensor's baseline:
  /// a projector or second camera, heightmap_shadows.h), an empty cell may also take the first
  /// seen cell straight away from that viewpoint within this many metres (ShadowEnds), when it is
  /// lower than the window's: the far end of the viewpoint's shadow, the surface it hides. A
  /// deep cavity's shadowed floor is longer than the window, which gives its cells by the wall
  /// the rim's height and leaves the rest 0 (a 60 mm deep cavity 0.7 m off the projector's foot,
  /// under a sensor 1 m up, hides 42 mm of its floor). 0: off.
  double shadow_reach = 0.08;
  /// Flying pixels (FlyingPixels, with these as its step and tolerance, metres; step 0: no
  /// filter) are dropped before the points are binned, so the fill gives their cells the surface
  /// around them. Mixed readings at a cavity's rim otherwise land over the floor by the wall and
  /// the hole reads a cell narrower on one side (structured light flies 30% of step pixels: the
  /// deodorants jammed on their 60 mm holes' rims; docs/SENSORS.md).
  double flying_pixel_step = 0.010;
  double flying_pixel_tolerance = 0.002;
  /// @throws InputError "--fill-radius: must be in [0, 20], ...", "--shadow-reach-mm: must be in
  /// [0, 500], ..." or "--flying-pixel-step-mm: must be 0 (off) or in (4 x tolerance, 1000] ...",
  /// named as the CLI's flags.
  void Validate() const;
};

/// Flying pixels of a depth image (CV_32FC1, metres along the optical axis, 0: no reading):
/// CV_8UC1, 255 where a pixel lies between the two sides of a depth step, which real surfaces do
/// not. Along a row or a column, each side's level is its nearest present reading within four
/// pixels (shadows and steep walls leave gaps next to a step) where the next one agrees within
/// `tolerance`, or the next one where the one after agrees and the nearest is more than 2
/// `tolerance` off it (a neighbour that flies too; on a curved surface it is a slope away). A pixel
/// flies when both sides have a level, the levels differ by at least `step`, its depth is more
/// than `tolerance` inside both and off one of its two nearest readings by `tolerance` (three in a
/// row at one depth are a surface); or when one side has no reading (a shadow: the reading across the
/// step is missing), the other a level, and the pixel is more than 2 `tolerance` off it. A ramp
/// (a side without a level), a thin ridge (not between its sides), a surface's edge at a shadow (on
/// its own level) and sensor noise (well under `tolerance`) are kept.
/// @throws InputError unless step > 4 tolerance > 0 and depth is CV_32FC1.
cv::Mat FlyingPixels(const cv::Mat& depth, double step, double tolerance);

/// Two aligned channels on the workspace grid, rows along +y and columns along +x of W.
struct Heightmap {
  cv::Mat gray;    ///< (rows x cols) CV_8UC1: intensity of the highest point.
  cv::Mat height;  ///< (rows x cols) CV_32FC1: metres above the table, 0 where nothing was seen.

  int rows() const { return gray.rows; }
  int cols() const { return gray.cols; }
  /// Columns [col0, col0 + ncols) as a new (deep-copied) heightmap.
  Heightmap Columns(int col0, int ncols) const;
};

/// Builds the heightmap of one frame on the workspace grid. Points below the table (z < -5 mm)
/// or outside the grid are dropped; heights are clipped to [0, workspace max_height].
/// @throws InputError if the frame fails RgbdFrame::Validate.
Heightmap ComputeHeightmap(const RgbdFrame& frame, const geometry::Workspace& workspace, const HeightmapOptions& options = {});

/// The kit half (columns [0, cols/2)) and the object half (the rest).
Heightmap KitHalf(const Heightmap& full, const geometry::Workspace& workspace);
Heightmap ObjectHalf(const Heightmap& full, const geometry::Workspace& workspace);

/// The point in W (metres) at continuous full-grid (row, col) `rc`, at the height of its cell
/// (clamped to the grid): where a suction or place action aims.
Eigen::Vector3d SurfacePoint(const Heightmap& hm, const geometry::Workspace& ws, const Eigen::Vector2d& rc);

/// Writes PREFIX_gray.png (8-bit), PREFIX_depth.png (uint16 height above the table in counts of
/// kDepthUnit, 0.1 mm) and, first, PREFIX_depth.json ({"depth_unit_m": 0.0001, ...}), the unit of
/// PREFIX_depth.png.
/// @throws InputError naming the file on a bad heightmap or a height outside 0 to 6.5535 m
/// ("DIR/PREFIX_depth.png: height at row R, col C is 7 m; a uint16 PNG in 0.1 mm units holds ...").
void WriteHeightmap(const std::filesystem::path& dir, const std::string& prefix, const Heightmap& hm);
/// Reads what WriteHeightmap wrote, in the unit PREFIX_depth.json declares; without that file (or
/// its key) PREFIX_depth.png is whole millimetres, as form2fit wrote before.
/// @throws InputError naming the file (and field) on missing files, unreadable images, wrong types,
/// mismatched sizes or a bad depth_unit_m.
Heightmap ReadHeightmap(const std::filesystem::path& dir, const std::string& prefix);
/// The heightmap as WriteHeightmap then ReadHeightmap return it, without files: heights rounded to
/// kDepthUnit, bit for bit what the reader returns; for labels computed before writing that must
/// equal the labels recomputed after reading.
/// @throws InputError as WriteHeightmap, naming `depth_path` (the file it stands for).
Heightmap QuantiseHeightmap(const Heightmap& hm, const std::filesystem::path& depth_path);

}  // namespace form2fit::perception
