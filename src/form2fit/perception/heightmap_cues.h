#pragma once
/// Heightmap cues: what the collector, the planner and the shape fit read off a heightmap without
/// a network, each cue with one rule (the same on simulated and real heightmaps).

#include <vector>

#include <Eigen/Core>
#include <opencv2/core.hpp>

#include "form2fit/geometry/workspace.h"
#include "form2fit/perception/heightmap.h"

namespace form2fit::perception {

/// Heights above this (metres) count as raised: a kit on the kit half, an object on the object half.
inline constexpr double kKitMinHeight = 0.005;

/// The height of a kit's top surface on its half of the heightmap: the median over the outermost
/// band (3 cells) of its raised cells, the plate's edge, which objects seated in the kit or placed
/// on it do not cover. NaN when nothing is raised.
double KitTopHeight(const Heightmap& kit_half);
/// Kit-half cells at least `recess` metres below the kit's top (all cells when nothing is raised).
cv::Mat RecessedCells(const Heightmap& kit_half, double recess);

/// Cells (CV_8UC1, 255) where the heights within `radius` metres (a disc of cells; at least one
/// cell) span at most `flatness` metres and all lie above `min_height`: where a suction cup of
/// that radius can seal.
cv::Mat FlatCells(const cv::Mat& height, double radius, double pixel_size, double flatness, double min_height = -1);

/// The raised regions of a height image (metres, any grid): cells above `min_height`, 8-connected,
/// labelled 1, 2, ... (CV_32SC1; 0: not raised). An object on the object half is one region.
cv::Mat RaisedRegions(const cv::Mat& height, double min_height);
/// The raised region (RaisedRegions' rule) that holds cell (row, col) of `height`, as a CV_8UC1
/// mask (255: in it); empty when the cell lies off the image or is not raised.
cv::Mat RaisedRegionAt(const cv::Mat& height, int row, int col, double min_height);

/// The W points (cell centres, metres) of the set cells of `mask`, a half's grid whose first
/// column is column `col0` of the workspace grid: an object's footprint.
std::vector<Eigen::Vector2d> FootprintOf(const cv::Mat& mask, const geometry::Workspace& ws, int col0);

}  // namespace form2fit::perception
