#pragma once
/// What the networks see: a half heightmap (kit or object half) as a 2-channel float image at the
/// profile's resolution, and the conversion of pixel coordinates between the heightmap grid and
/// the network's. The same functions serve training, the planner and the collector, on simulated
/// or real heightmaps. No libtorch in this header.

#include <Eigen/Core>
#include <opencv2/core.hpp>

#include "form2fit/perception/heightmap.h"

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

/// Where the kit stream's rotation (networks.h RotateImages: counter-clockwise in (x = col,
/// y = row) by `angle` about the image centre (rows / 2, cols / 2)) moves the continuous point
/// `rc` of an image of `rows` x `cols`.
Eigen::Vector2d RotatePoint(const Eigen::Vector2d& rc, double angle, int rows, int cols);

}  // namespace form2fit::nn
