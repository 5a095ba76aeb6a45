#pragma once
/// ORB-PE, the paper's pose-estimation baseline (Table I): ORB features (OpenCV) on the gray
/// heightmap of the observed object, matched to the features of a canonical view of the same
/// object whose pose, and so whose transform into its kit slot, is known beforehand; a rigid fit
/// by RANSAC turns the matches into the observed object's pose change into the kit. It needs
/// that object-specific prior (a canonical view per object type), which Form2Fit does not.

#include <optional>

#include <opencv2/core.hpp>

#include "form2fit/geometry/transform.h"
#include "form2fit/geometry/workspace.h"
#include "form2fit/perception/heightmap.h"
#include "form2fit/planning/pose_estimate.h"

namespace form2fit::eval {

struct OrbOptions {
  int upsample = 4;        ///< the 2 mm cells are enlarged this much (ORB's 31-pixel patches need it).
  int features = 500;      ///< ORB features per view.
  int margin_cells = 12;   ///< crop: the mask's bounding box plus this many cells.
  int fast_threshold = 10; ///< ORB's FAST corner threshold (gray levels).
  int canonical_views = 12;  ///< the prior: views of each object type turned in equal steps.
  geometry::RansacOptions ransac{1000, 0.004, 4, 0};  ///< metres.
};

/// A view of one object on the object half: its gray heightmap crop with the ORB features, and
/// where it lies.
struct OrbView {
  std::vector<cv::KeyPoint> keypoints;
  cv::Mat descriptors;
  std::vector<Eigen::Vector2d> points_W;  ///< each keypoint in W (metres).
  int cells = 0;                          ///< mask cells.
};

/// Features of the object under `mask` (CV_8UC1, the object half's grid) in `object_half`.
/// @throws InputError if the mask does not fit the half.
OrbView MakeOrbView(const perception::Heightmap& object_half, const cv::Mat& mask, const geometry::Workspace& ws,
                    const OrbOptions& options = {});

struct OrbMatch {
  bool valid = false;
  int matches = 0;
  geometry::RigidFit2 fit;  ///< observed xy -> canonical xy, metres in W.
};

/// Matches an observed view to the canonical view (Hamming distance, cross-checked) and fits the
/// rigid transform observed -> canonical.
OrbMatch MatchOrb(const OrbView& observed, const OrbView& canonical, const OrbOptions& options = {});

}  // namespace form2fit::eval
