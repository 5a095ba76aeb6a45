#pragma once
/// The Form2Fit planner (paper, Sec. "Planner"): candidate picks from the suction map on the object
/// half, candidate places from the place map on the kit half, and for every pick x place pair and
/// every kit rotation the L2 distance between the object descriptor at the pick and the kit
/// descriptor at the place (in that rotation's image); the lowest gives the pick p, the place q and
/// the turn theta. Vectorised as one matrix product per rotation. Works on the outputs of
/// nn::Model, so it runs the same on simulated and real heightmaps.

#include <cmath>
#include <limits>
#include <vector>

#include <Eigen/Core>
#include <opencv2/core.hpp>

#include "form2fit/common/json.h"
#include "form2fit/geometry/workspace.h"
#include "form2fit/nn/model.h"
#include "form2fit/perception/heightmap.h"
#include "form2fit/planning/shape_fit.h"

namespace form2fit::planning {

struct PlannerOptions {
  /// Candidates: every pixel whose probability is at least this fraction of the map's maximum
  /// (the original implementation's rule, 0.1) ...
  double threshold_fraction = 0.1;
  /// ... or, when > 0, the top k pixels by logit (the paper's wording), for picks and for places.
  int top_k = 0;
  /// When > 0, the picks alone: the top k of the suction map (places keep the rule above). The
  /// suction map of a trained network is confident over much of each object, and every pick
  /// candidate can win the matching, edges included; 30 sealed every time on tape-runner.
  int pick_top_k = 30;
  /// At most this many candidates per map, the most probable (bounds the cost).
  int max_candidates = 400;
  /// Pair distance over a patch: the mean descriptor distance of the pixels at offsets
  /// {-r, 0, r}^2 (network pixels) around the pick and, in the rotation's frame, the place, so that
  /// one chance coincidence of two descriptors cannot win (0: single pixels, as in the paper).
  int patch_radius = 6;
  /// When > 0, the patch is the object itself instead: every offset within this radius (metres,
  /// on a grid of `object_patch_stride`) whose object-half pixel belongs to the raised region under
  /// the pick (a heightmap cue, the same connected region the pose fit takes), so the whole
  /// object's descriptors vote for each place and turn, with squared distances: the score the
  /// placement cross-entropy trains (nn::LossOptions::placement_radius, 80 mm). 120 mm takes in
  /// the whole of a long object from a pick at one end (a deodorant, a tape runner, a tool), whose
  /// far end breaks its near symmetry and fixes where along its length it goes (the choice and its
  /// measurements: docs/RESULTS.md, issue 13, thirteenth step; it was 80 mm, before that 40).
  /// 0: the {-r,0,r}^2 patch.
  double object_patch_radius = 0.120;
  double object_patch_stride = 0.008;
  /// The turn between bins: a parabola through the best pair's distances at its rotation and the
  /// two neighbouring ones gives a fraction of a bin (at most half) to add (false: whole bins).
  bool sub_bin_turn = true;
  /// The place between network pixels (SubPixelPlace): the same parabola, along each axis of the
  /// chosen rotation's kit image, through the pair's distances about the best of the matched
  /// pixel and its neighbours (false: the network pixel's centre).
  bool sub_pixel_place = true;
  /// The best pair refined on interpolated descriptors (RefinePair) instead: its place searched on
  /// a continuous grid of the rotation's image (kit descriptors sampled bilinearly), the
  /// neighbouring rotations refined alike at the same place, the best of them kept and the
  /// parabola drawn through their refined distances (the flags above still say whether the
  /// place and the sub-bin turn are used). Off: measured mixed (docs/NETWORKS.md, "The fine
  /// search").
  bool fine_search = false;
  /// Then the whole object decides (EstimatePose): the raised region under the pick against the
  /// kit cells within the object's reach (+ pose_fit_margin cells) of the chosen place that are
  /// place candidates and lie pose_fit_recess below the kit's top (the hole, not its rim); the
  /// consensus rotation and the rigid fit give theta and where the pick point lands (q)
  /// (measured: docs/RESULTS.md, "Flips"). false: the best pair alone decides, as in the paper
  /// (`--no-pose-fit`).
  bool pose_fit = true;
  /// The pose fit is taken only when it turns the object at most this far from the best pair's
  /// turn (radians; pi: always): a fit that turns it further round (a half turn) is overruled by
  /// the descriptors, and the plan keeps the pair's turn and place. Since the kit stream's
  /// upsampling was made exact the pair's half-turn choice is the better one on the training kits
  /// (full planner, tuning seeds 11-14: fruits 292 -> 300 of 320, deodorants 318 -> 340 of 400,
  /// the others within one placement; 40 degrees lost 6 of 80 on the novel hexagon):
  /// docs/RESULTS.md, issue 13, sixteenth step.
  double pose_fit_max_turn = 150 * M_PI / 180;
  double pose_fit_margin = 4;          ///< cells.
  double pose_fit_recess = 0.003;      ///< metres below the kit's top that count as hole.
  double pose_fit_min_height = 0.003;  ///< metres: object cells for the fit.
  /// Last, the shape's own finish (FitShape): the footprint nudged to sit deepest in the kit's
  /// recess, within `shape` limits of the plan, and the half turn when the outline clearly fits
  /// better so (`--no-shape-fit`: off).
  bool shape_fit = true;
  ShapeFitOptions shape;
  /// Picks only where the object half is raised above this (metres, network pixel means; 0: off).
  double pick_min_height = 0.003;
  /// Picks only where the object's top is flat over a disc of this radius (metres; 0: off): the
  /// heights under it span less than pick_flatness, a heightmap cue for where a suction cup seals
  /// (the cell's cup: 4 mm radius, 2 mm). Ignored when no candidate would be left.
  double pick_flat_radius = 0.006;
  double pick_flatness = 0.0015;
  /// When no pick is flat over pick_flat_radius, the same rule over this smaller disc (metres;
  /// 0: none) before the rule is ignored: the cup's own radius, for tops too narrow for the wider
  /// disc (a nut's ring: 9 mm wide at its flats, every pick on it failed to seal without it).
  double pick_flat_fallback_radius = 0.004;
  /// Optional masks (CV_8UC1 at network resolution, empty: everywhere): where picks and places
  /// may be.
  cv::Mat pick_mask, place_mask;
  /// @throws InputError on a value out of range, named as the CLI's flag ("--threshold: ...").
  void Validate() const;
};

/// The two planners every results table reports side by side:
/// - "paper": the paper's planner alone: the three networks and the pick x place x 20-rotation
///   descriptor search (Sec. "Planner"); no pose fit, no shape fit, no flat-pick rule. The pair
///   distance keeps `patch_radius` (a mean of descriptor distances over a patch, a form of the
///   paper's distance) and `pick_top_k`.
/// - "full" (the default): the paper's planner finished by this project's steps (pose fit, shape
///   fit, flat picks), the defaults of PlannerOptions.
/// @throws InputError "--planner: unknown planner 'X' (known: paper, full)".
PlannerOptions PlannerPreset(const std::string& name);

struct Candidate {
  Eigen::Vector2i pixel;  ///< network pixel (row, col) of its half.
  float probability = 0;
};

/// Where the pair distance looks around a pick: offsets (network pixels, the same in the object
/// image and in rotation k's kit image) and a weight per pick and offset; the distance of a pair
/// is the weighted mean of the descriptor distances at pick + o and place + o.
struct PatchWeights {
  std::vector<Eigen::Vector2i> offsets;  ///< offsets[0] is (0, 0), always.
  Eigen::MatrixXf weights;               ///< picks x offsets, >= 0; each row's sum > 0.
  /// Mean squared distances (the placement cross-entropy's score, nn/losses.h) instead of means
  /// of distances.
  bool squared = false;
};
/// The {-r, 0, r}^2 patch, every offset weighted 1 (r = 0: the pick pixel alone, as in the paper).
PatchWeights GridPatch(size_t picks, int radius);
/// The object patch: the offsets within `radius` on a grid of `stride`, weighted 1 where the
/// object pixel belongs to the same region of `regions` (CV_32SC1 labels at network resolution,
/// 0: no object) as the pick, else 0; squared distances, as the matching network is trained to
/// rank places (LossOptions::placement_weight).
PatchWeights ObjectPatch(const std::vector<Candidate>& picks, const cv::Mat& regions, int radius, int stride);

/// The matching step alone, on descriptors: for each pick (object pixel) and place (kit pixel of
/// the kit half) and rotation k, d = || object(pick) - kit_k(RotatePoint(window(place), k)) ||.
struct MatchResult {
  int pick = -1, place = -1, rotation = -1;  ///< indices of the best pair and rotation.
  double distance = 0;
  /// distances[k] is a (picks x places) matrix; +inf where the rotated place leaves the image.
  std::vector<Eigen::MatrixXf> distances;
};
/// The rotations are spread over common/threads.h InferenceThreads(); the result does not depend
/// on how many (the least distance over rotations is taken in rotation order: the first wins a tie).
/// A squared patch's products run on planning/row_dots.h (AVX2 and FMA where the CPU has them), so
/// distances agree across CPUs to float rounding, not bit for bit.
MatchResult MatchCandidates(const nn::DescriptorMap& object, const nn::KitDescriptorSet& kit,
                            const std::vector<Candidate>& picks, const std::vector<Candidate>& places, int patch_radius = 0);
MatchResult MatchCandidates(const nn::DescriptorMap& object, const nn::KitDescriptorSet& kit, const std::vector<Candidate>& picks,
                            const std::vector<Candidate>& places, const PatchWeights& patch);

/// The fraction of a bin (in [-0.5, 0.5]) to add to the best rotation: the vertex of the parabola
/// through the distances at the rotations before, at and after it; 0 when the three do not make
/// a minimum (not finite, or not convex).
double SubBinOffset(double before, double at, double after);

/// The pair distance MatchCandidates gives pick `row` (its pixel `pick`) against rotation image
/// `kit` at its pixel `centre`: the patch's weighted mean over offsets, descriptors off either
/// image reading as zeros; +inf when `centre` itself is off the image.
double PairDistanceAt(const nn::DescriptorMap& object, const nn::DescriptorMap& kit, const Eigen::Vector2i& pick, const PatchWeights& patch,
                      size_t row, const Eigen::Vector2i& centre);

/// Where, between network pixels, pick `row` (pixel `pick`) lands near kit-half pixel `place` in
/// rotation `rotation` (PlannerOptions::sub_pixel_place): in that rotation's image, the pixel
/// with the least pair distance among the one the place maps to and its eight neighbours, then
/// the parabola of SubBinOffset along each axis through its distance and its neighbours', turned
/// back to the kit half (network pixels, continuous (row, col)).
Eigen::Vector2d SubPixelPlace(const nn::DescriptorMap& object, const nn::KitDescriptorSet& kit_set, const Eigen::Vector2i& pick,
                              const PatchWeights& patch, size_t row, const Eigen::Vector2i& place, int rotation);

/// The pair distance at a continuous point `centre` of rotation image `kit` ((row, col), a
/// pixel's centre at +0.5): the patch's weighted mean over offsets of the distance between the
/// object descriptor at pick + offset and the kit descriptors sampled bilinearly at centre +
/// offset (zeros off either image); +inf when `centre` is off the image. PairDistanceAt is this
/// at a pixel's centre.
double InterpolatedPairDistance(const nn::DescriptorMap& object, const nn::DescriptorMap& kit, const Eigen::Vector2i& pick,
                                const PatchWeights& patch, size_t row, const Eigen::Vector2d& centre);

/// The best pair of the search, refined (PlannerOptions::fine_search).
struct RefinedPair {
  Eigen::Vector2d place = Eigen::Vector2d::Zero();  ///< kit half, network pixels, continuous (row, col).
  int rotation = -1;
  double rotation_offset = 0;  ///< bins, in [-0.5, 0.5] (SubBinOffset of the refined distances).
  double distance = 0;         ///< the refined distance at `place` and `rotation`.
};
/// Pick `row` (pixel `pick`) and kit-half pixel `place` at rotation `rotation`, refined on
/// interpolated descriptors (InterpolatedPairDistance): in the rotation's image the least
/// distance over a grid of half a pixel within 1.5 pixels of where the place maps to, then of an
/// eighth of a pixel about that; the same search at the neighbouring rotations about where the
/// refined place maps to in their images; a neighbour with a lower distance becomes the rotation
/// (at most kMaxRotationMoves times); the turn's fraction from the three refined distances.
RefinedPair RefinePair(const nn::DescriptorMap& object, const nn::KitDescriptorSet& kit_set, const Eigen::Vector2i& pick,
                       const PatchWeights& patch, size_t row, const Eigen::Vector2i& place, int rotation);
inline constexpr int kMaxRotationMoves = 2;

/// Candidates of a logit map (sigmoid probabilities), by the options' rule, in decreasing order.
/// `top_k` > 0 overrides options.top_k.
std::vector<Candidate> SelectCandidates(const cv::Mat& logits, const PlannerOptions& options, const cv::Mat& mask, int top_k = 0);

/// Network pixels (CV_8UC1, 255: yes) of a half whose centre cell lies on a flat raised top: over
/// a disc of `radius` metres around it the heights span less than `flatness`, and all are above
/// `min_height` (the pick cue of PlannerOptions::pick_flat_radius).
cv::Mat FlatPickPixels(const perception::Heightmap& half, int downsample, double pixel_size, double radius, double flatness, double min_height);
/// `mask` (network resolution of the object half, CV_8UC1; empty: everywhere) kept to the pixels
/// FlatPickPixels finds over options.pick_flat_radius, else over pick_flat_fallback_radius; `mask`
/// itself when neither leaves a pixel, or when pick_flat_radius is 0 (the flat-pick rule).
cv::Mat FlatPickMask(const perception::Heightmap& half, int downsample, double pixel_size, const PlannerOptions& options, const cv::Mat& mask);

/// One pick x place x rotation of the search with its pair distance (the lower, the better).
struct PairScore {
  Eigen::Vector2d pick_rc, place_rc;  ///< full grid, continuous (row, col): the network pixels' centres.
  int rotation = -1;
  double distance = 0;
};

/// The number of pairs Plan::top_pairs keeps.
inline constexpr int kTopPairs = 10;

/// The pick mask (network resolution of the object half, CV_8UC1, 255 at the one pixel) that keeps
/// the planner's picks to the network pixel under full-grid cell `pick_rc` (`plan --pick`, the
/// inspector's correspondences). @throws InputError "--pick: ..." when it is not on the object half.
cv::Mat PickMaskAt(const Eigen::Vector2d& pick_rc, const geometry::Workspace& ws, int downsample);

struct Plan {
  bool valid = false;                 ///< false when a map had no candidate.
  Eigen::Vector2d pick_rc, place_rc;  ///< full heightmap grid, continuous (row, col): object half, kit half.
  Eigen::Vector3d p_W = Eigen::Vector3d::Zero(), q_W = Eigen::Vector3d::Zero();  ///< metres; z from the heightmap.
  double theta = 0;                   ///< the suction tool's turn (radians): minus the kit rotation.
  int rotation = -1;
  double rotation_offset = 0;         ///< the sub-bin fraction added to the pair's rotation (bins).
  /// The sub-pixel move of the place (network pixels, (row, col) of the kit half) from its
  /// pixel's centre.
  Eigen::Vector2d place_offset = Eigen::Vector2d::Zero();
  int pair_rotation = -1;             ///< the rotation of the best pair, before the pose fit.
  bool pose_fitted = false;           ///< the pose fit decided theta and q.
  int pose_fit_matches = 0, pose_fit_inliers = 0;
  /// How far the pose fit turns the object from the pair's turn (radians, in [0, pi]; NaN when it
  /// did not fit): above PlannerOptions::pose_fit_max_turn, the fit was not taken.
  double pose_fit_turn_change = std::numeric_limits<double>::quiet_NaN();
  ShapeFit shape_fit;                 ///< the geometric finish (valid when applied).
  /// Where the object's footprint (its raised cells under the pick) lands under the final action:
  /// full-grid (row, col) cell centres on the kit half; drawn by DrawPlan.
  std::vector<Eigen::Vector2d> landing_rc;
  double distance = 0;
  /// The pick's best distance over the places at the half turn of the pair's rotation (NaN with
  /// an odd number of rotations): how sure the descriptors are of which way round the object goes.
  double half_turn_distance = std::numeric_limits<double>::quiet_NaN();
  std::vector<Candidate> picks, places;
  /// The best pairs of the descriptor search, best first (ties in pick order), at most one per
  /// pick and kTopPairs in all; the first has the distance of the pair the plan started from
  /// (another pick on the same object can tie with it: the object patch scores the whole object).
  std::vector<PairScore> top_pairs;
  cv::Mat suction_logits, place_logits;  ///< network resolution, object half and kit half.
  Json ToJson() const;
};

/// What the three networks make of one full heightmap, which the search then reads; computed once
/// for a heightmap, it serves any number of searches (both planners, other options, one pick).
struct NetworkOutputs {
  cv::Mat suction_logits, place_logits;  ///< network resolution: object half, kit half.
  nn::DescriptorMap object;              ///< the object half's descriptors.
  nn::KitDescriptorSet kit;              ///< the kit window's, at each rotation.
};
/// Runs the networks on `full`'s halves. @throws InputError as PlanStep.
NetworkOutputs RunNetworks(const nn::Model& model, const perception::Heightmap& full, const geometry::Workspace& ws);

/// Plans one assembly step on a full heightmap (kit half and object half).
/// @throws InputError if the heightmap does not match the workspace, the model was trained on
/// another grid (ModelInfo::workspace) or the model lacks a network.
Plan PlanStep(const nn::Model& model, const perception::Heightmap& full, const geometry::Workspace& ws, const PlannerOptions& options = {});
/// The same on the networks' outputs for `full` (RunNetworks), without running them again.
Plan PlanStep(const nn::Model& model, const perception::Heightmap& full, const geometry::Workspace& ws, const PlannerOptions& options,
              const NetworkOutputs& outputs);

/// A picture of a plan: the full gray heightmap with the candidates, the pick (circle), the place
/// (cross), the turn's direction and where the object's footprint lands (green), BGR 8-bit.
cv::Mat DrawPlan(const Plan& plan, const perception::Heightmap& full, const geometry::Workspace& ws, int downsample);
/// The suction (object half) and place (kit half) probability maps side by side as a heat map.
cv::Mat DrawMaps(const Plan& plan, const geometry::Workspace& ws);

}  // namespace form2fit::planning
