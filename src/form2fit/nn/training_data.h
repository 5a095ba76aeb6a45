#pragma once
/// Training and validation samples for the three networks, made from disassembly datasets
/// (data/dataset.h) by time reversal over whole sequences, and the paper's augmentation of the
/// kit half. No libtorch in this header.
///
/// Per step k of a sequence (labels from images and actions only):
/// - suction, kit half before the pick: positives at the pick points p_j of every object still in
///   the kit (j >= k; they were picked there later), negatives at this step's failed attempts;
///   valid region (a hit for the top-1 metric, never sampled as a negative) = the hole masks of
///   steps j >= k, i.e. where those objects lie.
/// - suction, object half after the place: positives at q_j (j <= k), valid = object masks j <= k.
/// - place, kit half after the pick: positive at p_k (the next place when assembling, which is
///   what teaches ordering on layered kits), valid = the holes emptied so far (j <= k), strict =
///   this step's hole. The full kit (before step 0) is a place image with no positive.
/// - matching: kit half after the pick and object half after the place, with the hole-to-object
///   pixel correspondences and the turn theta.
/// Points are continuous (row, col) on the heightmap half's grid; images are at network resolution.

#include <algorithm>
#include <filesystem>
#include <optional>
#include <string>
#include <utility>
#include <vector>

#include <Eigen/Core>
#include <opencv2/core.hpp>

#include "form2fit/common/random.h"
#include "form2fit/data/augment.h"
#include "form2fit/data/dataset.h"
#include "form2fit/data/dataset_reader.h"
#include "form2fit/geometry/workspace.h"
#include "form2fit/nn/options.h"

namespace form2fit::nn {

/// An image for the suction or place network with its labels.
struct MapSample {
  int source = 0, sequence = 0, step = 0;
  data::Split split = data::Split::kTrain;
  bool kit_half = true;                    ///< augmentable (the paper augments the kit half).
  cv::Mat input;                           ///< CV_32FC2 network input (inputs.h).
  std::vector<Eigen::Vector2d> positives;  ///< half-grid (row, col).
  std::vector<Eigen::Vector2d> negatives;  ///< explicit negatives (failed suction attempts).
  cv::Mat valid;                           ///< CV_8UC1 network resolution; all zero: none valid.
  cv::Mat strict;                          ///< place only: this step's hole (else empty).
  /// The capturing sensor's second viewpoint in W (SecondViewpoint, from the dataset's camera),
  /// for RecastShadows; none when its sensor has no baseline or the manifest records none.
  std::optional<Eigen::Vector3d> viewpoint_W;
};

/// A kit/object pair for the matching network.
struct MatchSample {
  int source = 0, sequence = 0, step = 0;
  data::Split split = data::Split::kTrain;
  cv::Mat kit, object;  ///< network inputs: kit half after the pick, object half after the place.
  /// With fine inputs (NetworkOptions::fine_input): the same two halves at the heightmap's own
  /// cells (NetworkInput at downsample 1), what the matching network then sees; else empty.
  cv::Mat kit_fine, object_fine;
  std::vector<std::pair<Eigen::Vector2d, Eigen::Vector2d>> correspondences;  ///< (kit-half rc, object-half rc).
  double theta = 0;                                                          ///< turn from kit to object, radians.
  cv::Mat other_holes;                         ///< CV_8UC1 network resolution: holes emptied by earlier steps (hard non-matches).
  std::optional<Eigen::Vector3d> viewpoint_W;  ///< as MapSample::viewpoint_W.
};

struct TrainingSet {
  geometry::WorkspaceConfig workspace;
  int downsample = 1;
  std::vector<std::string> sources;  ///< dataset directories.
  std::vector<std::string> kits;     ///< their kits.
  std::vector<MapSample> suction, place;
  std::vector<MatchSample> matching;
};

/// Reads every complete step of the datasets (all splits). Correspondences are subsampled to at
/// most `max_correspondences` per step (deterministic). With `fine_matching` the matching
/// samples also keep their halves at the heightmap's cells (MatchSample::kit_fine). @throws
/// InputError naming the file on a missing or corrupt dataset, or when the datasets' grids differ.
TrainingSet LoadTrainingSet(const std::vector<std::filesystem::path>& dirs, int downsample, int max_correspondences = 2000,
                            bool progress = false, bool fine_matching = false);

/// Mean and standard deviation of gray and height over the training split's images.
Normalisation ComputeNormalisation(const TrainingSet& set);

/// The shadows of a sensor's second viewpoint where a kit-half network input (CV_32FC2, gray and
/// height, `downsample` heightmap cells per pixel) now lies (TrainOptions::recast_shadows): the
/// pixels HeightmapShadows finds are read as ComputeHeightmap reads cells no point reached, the
/// lowest unshadowed pixel within the heightmap's fill radius (HeightmapOptions, in heightmap
/// cells) or, when lower, the unshadowed pixel at the shadow's far end (ShadowEnds, within the
/// heightmap's shadow_reach) giving its gray and height, else gray 0 and height 0. Other pixels
/// are unchanged.
void RecastShadows(cv::Mat& input, const geometry::Workspace& ws, int downsample, const Eigen::Vector3d& viewpoint_W);

/// The augmentation of AugmentKitHalf (data/augment.h) at network resolution: the kit half turned
/// by `angle` and shifted by `shift_rc` cells (heightmap grid). Inputs are resampled bilinearly,
/// masks nearest; positives and negatives that leave the half are dropped; with
/// `recast_shadows` and the sample's viewpoint, the turned input gets its new pose's shadows
/// (RecastShadows). Object-half samples are returned unchanged.
MapSample AugmentMapSample(const MapSample& s, const geometry::Workspace& ws, int downsample, double angle, const Eigen::Vector2d& shift_rc,
                           bool recast_shadows = false);
/// The kit image (and its fine image, on the heightmap's cells) and the kit ends of the
/// correspondences turned and shifted; theta becomes theta -
/// angle; correspondences whose kit end leaves the half are dropped; shadows as AugmentMapSample.
MatchSample AugmentMatchSample(const MatchSample& s, const geometry::Workspace& ws, int downsample, double angle,
                               const Eigen::Vector2d& shift_rc, bool recast_shadows = false);

/// The object image cut to at most `rows` x `cols` network pixels about the object (the mean of
/// the correspondences' object ends), inside the half (the fine image, with fine inputs, to the
/// same cells), and the object ends moved with it (TrainOptions::tight_canvas): the object and
/// its surroundings, without the rest of the half; about the half's middle when it has no
/// correspondences (a step's images share one size). Unchanged when the half is no larger.
MatchSample CropObjectWindow(const MatchSample& s, int rows, int cols, int downsample);

/// A random augmentation within the options' ranges that keeps every positive (map samples) or
/// every correspondence (match samples) inside the kit half, with the options' recast_shadows;
/// after 20 rejected draws, no augmentation.
MapSample RandomAugment(const MapSample& s, const geometry::Workspace& ws, int downsample, const TrainOptions& o, Rng& rng);
MatchSample RandomAugment(const MatchSample& s, const geometry::Workspace& ws, int downsample, const TrainOptions& o, Rng& rng);

/// Draws one training sample: uniformly over all of them, or (TrainOptions::balance_kits) from a
/// dataset drawn uniformly first. Without balancing it takes exactly one draw of `rng`.
template <typename Sample>
const Sample& DrawSample(const std::vector<const Sample*>& train, bool balance, Rng& rng) {
  if (!balance) return *train[UniformInt(rng, 0, static_cast<int>(train.size()) - 1)];
  std::vector<int> sources;
  for (const Sample* s : train)
    if (std::find(sources.begin(), sources.end(), s->source) == sources.end()) sources.push_back(s->source);
  std::sort(sources.begin(), sources.end());
  const int source = sources[UniformInt(rng, 0, static_cast<int>(sources.size()) - 1)];
  std::vector<const Sample*> of_source;
  for (const Sample* s : train)
    if (s->source == source) of_source.push_back(s);
  return *of_source[UniformInt(rng, 0, static_cast<int>(of_source.size()) - 1)];
}

}  // namespace form2fit::nn
