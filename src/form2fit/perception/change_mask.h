#pragma once
/// Masks from image differences (paper, Sec. "Matching Network Dataset": "we first compute the
/// masks of the object (both inside and outside the kit) using the images' difference"). From two
/// heightmaps of the same workspace, the cells where the height dropped (an object left) or rose
/// (an object arrived), cleaned of sensor specks, and cut down to the piece that touches the action.

#include <optional>

#include <Eigen/Core>
#include <opencv2/core.hpp>

#include "form2fit/perception/heightmap.h"

namespace form2fit::perception {

enum class Change { kRemoved, kAdded };

struct ChangeMaskOptions {
  double min_height_change = 0.004;  ///< metres; a 4 mm change is an object, less is noise.
  int open_radius = 1;               ///< cells; opening (square window) removes specks and slivers.
  int close_radius = 1;              ///< cells; closing (square window) fills pinholes left by dropout.
  int seed_search_radius = 6;        ///< cells around the seed searched when the seed is off the mask.
};

/// (rows x cols) CV_8UC1, 255 where the height changed the asked way by at least
/// min_height_change, after opening and closing. With a seed (row, col), only the connected
/// piece containing the seed (or, if the seed is off the mask, the largest piece touching its
/// neighbourhood) is kept; empty if there is none. @throws InputError if sizes or types differ.
cv::Mat ChangeMask(const Heightmap& before, const Heightmap& after, Change change, const ChangeMaskOptions& options = {},
                   const std::optional<Eigen::Vector2i>& seed_rc = std::nullopt);

/// Intersection over union of two binary masks (nonzero = in); 1 when both are empty.
double MaskIoU(const cv::Mat& a, const cv::Mat& b);

}  // namespace form2fit::perception
