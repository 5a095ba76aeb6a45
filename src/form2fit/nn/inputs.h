#pragma once
/// What the networks see: a half heightmap (kit or object half) as a 2-channel float image at the
/// profile's resolution, and the conversion of pixel coordinates between the heightmap grid and
/// the network's. The same functions serve training, the planner and the collector, on simulated
/// or real heightmaps. No libtorch in this header.

#include <cmath>
#include <cstdint>

#include <Eigen/Core>
#include <opencv2/core.hpp>

#include "form2fit/perception/heightmap.h"
#include "form2fit/perception/heightmap_cues.h"

namespace form2fit::nn {

/// CV_32FC2 (gray / 255, height in metres), each network pixel the mean of a `downsample` x
/// `downsample` block of cells. @throws InputError if the half is empty, its size is not a
/// multiple of `downsample`, or a height is not finite.
cv::Mat NetworkInput(const perception::Heightmap& half, int downsample);

/// A CV_8UC1 mask at network resolution: a pixel is set when any of its cells is.
cv::Mat DownsampleMask(const cv::Mat& mask, int downsample);

/// Continuous (row, col) on the heightmap grid <-> on the network's grid (cell (r, c) of the
/// heightmap lies in network pixel (r / downsample, c / downsample)).
inline Eigen::Vector2d ToNetworkRc(const Eigen::Vector2d& rc, int downsample) { return rc / downsample; }
inline Eigen::Vector2d FromNetworkRc(const Eigen::Vector2d& rc, int downsample) { return rc * downsample; }

/// The pixel (r, c) holding continuous network point `rc_net` of an h x w image; false if
/// outside.
inline bool PixelOf(const Eigen::Vector2d& rc_net, int h, int w, int& r, int& c) {
  r = static_cast<int>(std::floor(rc_net.x()));
  c = static_cast<int>(std::floor(rc_net.y()));
  return r >= 0 && r < h && c >= 0 && c < w;
}
/// Index of pixel (r, c) of image `image` in a batch of h x w maps flattened image-major.
inline int64_t Flat(int64_t image, int r, int c, int h, int w) { return (image * h + r) * w + c; }

/// The square window of the kit stream (paper: the kit half goes in rotated about the kit's
/// centre): centred on the bounding box of the kit half's raised pixels (the kits; a heightmap
/// cue, so it works on real images), as wide as that box's diagonal plus a margin, so that no
/// kit pixel leaves the image at any rotation; pixels outside the half are the table (zero).
/// Cropping to it also makes the 20 rotated images much smaller than the half.
struct KitWindow {
  Eigen::Vector2d centre = Eigen::Vector2d::Zero();  ///< network pixels, continuous (row, col) of the half.
  int size = 0;                                      ///< side, network pixels (even).
  /// Half (row, col) -> window (row, col), and back.
  Eigen::Vector2d ToWindow(const Eigen::Vector2d& rc) const { return rc - centre + Eigen::Vector2d(size / 2.0, size / 2.0); }
  Eigen::Vector2d FromWindow(const Eigen::Vector2d& rc) const { return rc + centre - Eigen::Vector2d(size / 2.0, size / 2.0); }
};
/// Network pixels of margin around the kits' bounding box.
inline constexpr int kKitWindowMargin = 4;
/// The window of a kit-half network input (CV_32FC2); the whole half's diagonal when nothing is
/// raised. `tight`: as wide as twice the distance from the centre to the farthest raised pixel's
/// far corner instead (plus the margin), what any turn about the centre needs: the same for a kit
/// square to the grid, up to a third narrower for one turned 45 degrees, whose bounding box
/// overstates it (training's turned kits, TrainOptions::tight_canvas).
KitWindow FindKitWindow(const cv::Mat& kit_input, bool tight = false);
/// The window's pixels (size x size CV_32FC2), zero outside the half.
cv::Mat CropKitWindow(const cv::Mat& kit_input, const KitWindow& window);
/// The same window on an input `factor` times finer (NetworkOptions::fine_input): centre and
/// size times `factor`, so that its pixel blocks are the window's pixels and both turn about the
/// same point.
KitWindow ScaledWindow(const KitWindow& window, int factor);
/// The kit stream's image of `window`: cut from `kit_cells` (the half on the heightmap's cells,
/// `factor` times finer: NetworkOptions::fine_input) when it is not empty, else from `kit_input`.
cv::Mat KitWindowImage(const cv::Mat& kit_input, const cv::Mat& kit_cells, const KitWindow& window, int factor);

/// Where the kit stream's rotation (networks.h RotateImages: counter-clockwise in (x = col,
/// y = row) by `angle` about the image centre (rows / 2, cols / 2)) moves the continuous point
/// `rc` of an image of `rows` x `cols`.
Eigen::Vector2d RotatePoint(const Eigen::Vector2d& rc, double angle, int rows, int cols);

}  // namespace form2fit::nn
