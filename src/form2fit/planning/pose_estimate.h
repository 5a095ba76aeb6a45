#pragma once
/// Form2Fit's object-to-kit pose from its descriptors (the paper's ADD benchmark, Table I): every
/// object pixel is matched to its nearest hole pixel in descriptor space in each of the kit
/// stream's rotations; the consensus rotation is found in two stages: the rotation whose matches
/// are nearest on average in descriptor space says which way round the object goes, and among it
/// and its two neighbouring rotations the one whose matches agree best on a single shift between
/// the object image and the rotated kit image (a vote) gives the bin. Its matches give a rigid
/// transform in the plane (RANSAC over two-point samples, then least squares on the inliers),
/// turned between bins by the distances and votes of the neighbouring rotations, and lifted to 3D
/// with the heights of the heightmap (the rigid fit: geometry/rigid_fit.h).

#include <cstdint>
#include <vector>

#include <Eigen/Core>
#include <opencv2/core.hpp>

#include "form2fit/common/json.h"
#include "form2fit/geometry/rigid_fit.h"
#include "form2fit/geometry/transform.h"
#include "form2fit/geometry/workspace.h"
#include "form2fit/nn/model.h"
#include "form2fit/perception/heightmap.h"

namespace form2fit::planning {

/// How the consensus rotation is chosen among the kit stream's rotations.
enum class RotationConsensus {
  /// The lowest mean distance from each object pixel to its nearest hole pixel picks a rotation;
  /// the most votes among it and its two neighbours pick the bin (ties: the lower mean distance).
  kDistanceThenVotes,
  /// The most matches agreeing (within a pixel) on the rotation's best shift, over all rotations
  /// (ties: the lower mean distance). The rule before the twentieth step of issue 13: on a compact
  /// object (a lemon) nearly every match agrees at the half turn too, the vote saturates and the
  /// half turn wins often; the mean distance tells the two apart, the vote tells neighbouring
  /// bins apart better (an elongated box's matches one bin off scatter along its length).
  kTranslationVotes,
};

struct PoseEstimateOptions {
  geometry::RansacOptions ransac;  ///< inlier threshold in metres.
  RotationConsensus consensus = RotationConsensus::kDistanceThenVotes;
  /// Turn the fit between bins: the rigid fit of one rotation's matches keeps that rotation's
  /// angle (the nearest descriptors of a kit image turned by k bins sit where an object turned k
  /// bins would), so the turn is the consensus bin plus the mean of the vertices of the parabolas
  /// through the mean distances and through the votes at it and its neighbours (SubBinOffset);
  /// the translation then takes the fit's inliers' centroids onto each other.
  bool sub_bin_turn = true;
  /// Match only every stride-th object pixel in each direction (network pixels), to bound the cost.
  int stride = 1;
};

struct PoseEstimate {
  bool valid = false;
  int rotation = -1;         ///< the consensus rotation index of the kit stream.
  double rotation_offset = 0;  ///< bins, in [-0.5, 0.5], added to `rotation` (sub_bin_turn); 0 without.
  std::vector<double> rotation_cost;  ///< mean nearest-descriptor distance per rotation.
  std::vector<int> rotation_votes;    ///< matches agreeing (within a pixel) on the rotation's best shift.
  int matches = 0;           ///< object pixels matched at the consensus rotation.
  geometry::RigidFit2 fit;   ///< object xy -> kit xy, metres in W.
  double dz = 0;             ///< the object's rise (metres): hole floor minus the object's resting height.
  /// The change of the object's pose, object half -> kit hole: X_WO_in_kit = change * X_WO_outside.
  geometry::RigidTransform change = geometry::RigidTransform::Identity();
  Json ToJson() const;
};

/// On descriptors (testable without a network): `object` the object half's map, `kit` the kit
/// stream's rotations, `object_mask` and `hole_mask` CV_8UC1 on the heightmap grid of the object
/// and kit halves (image-difference masks from collection), `full` the heightmap the masks
/// belong to (for the heights), `downsample` the network's. Invalid when a mask is empty at
/// network resolution or RANSAC finds no consensus. @throws InputError on sizes that do not fit.
PoseEstimate EstimatePose(const nn::DescriptorMap& object, const nn::KitDescriptorSet& kit, const cv::Mat& object_mask,
                          const cv::Mat& hole_mask, const perception::Heightmap& full, const geometry::Workspace& ws,
                          int downsample, const PoseEstimateOptions& options = {});

/// Runs the matching network on `full` and estimates as above.
PoseEstimate EstimatePose(const nn::Model& model, const perception::Heightmap& full, const cv::Mat& object_mask,
                          const cv::Mat& hole_mask, const geometry::Workspace& ws, const PoseEstimateOptions& options = {});

/// The fraction of a bin (in [-0.5, 0.5]) to add to consensus rotation k (PoseEstimateOptions::
/// sub_bin_turn): the mean of SubBinOffset (planner.h) through the mean distances and through the
/// negated votes at the rotations before, at and after k (cyclic); 0 with fewer than three.
double SubBinTurn(const std::vector<double>& cost, const std::vector<int>& votes, int k);

/// The pose change in 3D from a planar fit (object xy -> kit xy in W) and a rise: a turn about
/// +z by fit.angle and a translation (fit.t, dz).
geometry::RigidTransform LiftToSpace(const geometry::RigidFit2& fit, double dz);

}  // namespace form2fit::planning
