#pragma once
/// A geometric finish for a planned placement: the object's footprint (its raised cells seen from
/// above, on the object half) is moved by the planned action and nudged, in shift and turn, to sit
/// as deep inside the kit's recess as it can, at full heightmap resolution. The descriptors choose
/// the hole and the turn to within a network pixel and a rotation bin; a cavity's wall clearance
/// is a millimetre or two, so the last step is the shape's own (not in the paper, which places
/// at the network's resolution; `--no-shape-fit` turns it off). Optionally it also tries other
/// turns (the half turn, or all of N) and takes one only when the shape clearly fits better that
/// way round: geometry overrules the descriptors' turn only where the outline tells.

#include <vector>

#include <Eigen/Core>
#include <opencv2/core.hpp>

#include "form2fit/common/json.h"
#include "form2fit/geometry/workspace.h"
#include "form2fit/perception/heightmap.h"

namespace form2fit::planning {

struct ShapeFitOptions {
  double max_shift = 0.008;            ///< metres, each way in x and y.
  double max_turn = 12 * M_PI / 180;   ///< radians, each way.
  /// Depth inside the hole (metres) beyond which a footprint point counts as fully inside: the
  /// score is the mean over the footprint of min(depth, saturation) inside and outside_weight x
  /// depth (negative) outside, so the walls, not the middle, decide, and a corner on the rim
  /// (which keeps the object from seating) costs more than a margin gains.
  double saturation = 0.004;
  double outside_weight = 4;
  /// What a change costs in score (metres of depth per metre that the footprint's points move,
  /// root-mean-square: a shift's length, or a turn times the footprint's radius about its
  /// centroid), so that a hole that hardly tells poses apart (a wide cavity: the deodorants'
  /// upper layer, 0.61 -> 0.75) keeps the plan. It leaves a tight fit a little short of the
  /// middle of its clearance.
  double move_cost = 0.02;
  /// The hole: the kit cells at most floor_tolerance above its floor, the floor_quantile of the
  /// kit heights under the planned footprint: what the object will rest on (a layered kit's lower
  /// hole stays apart from the cavity above it; an upper slot's floor is the tops of the objects
  /// it rests on).
  double floor_quantile = 0.5;
  double floor_tolerance = 0.003;
  /// Also try the other of `turns` evenly spaced turns (2: the half turn; 1: none) and take the
  /// best of them when its score beats the planned one's by turn_margin metres; the half turn
  /// (turns even) is refined on its own and needs half_turn_margin. Under the structured-light
  /// sensor (0.35 mm per pixel, shadows in deep cavities) the old margins (0.15 and 0.01 mm,
  /// chosen on noise-free images) turned the deodorants wrong more often than right: 618
  /// placements on tuning seed 12 with the half turn scored but never taken put the best
  /// half-turn margin at 0.1-0.3 mm (574 right against 544 at 0.01 mm, deodorants 112 / 95 of
  /// 142), and on tuning seed 11 (40 trials each) 0.5 / 0.1 mm gave deodorants 0.49 -> 0.605,
  /// black-floss 1.00 -> 1.00, fruits 0.88 -> 0.85, the bracket 0.69 -> 0.68, tools 0.81 -> 0.81
  /// (docs/RESULTS.md). An outline that fits both ways ties and keeps the plan's turn.
  int turns = 20;
  double turn_margin = 0.0005;
  double half_turn_margin = 0.0001;
  /// Other turns are tried only when the plan's fit scores below this fraction of `saturation`:
  /// a hole that does not hold the footprint tightly does not tell turns apart.
  double informative = 0.95;
  /// When > 0, other turns are tried only where the hole the refined footprint lands in (its
  /// connected recess) has at least this many cells per footprint cell. Under structured light
  /// (tuning seed 11) the deodorants' wrong turns came mostly where the hole seen was smaller
  /// than the object (0.0-0.92; their right ones 0.71-1.05), the other kits' right ones at
  /// 1.04-1.38; 0.95 did not help the deodorants (docs/RESULTS.md). 0: off (the default).
  double min_hole = 0;
};

/// The height of a kit's top surface on its half of the heightmap: the median over the outermost
/// band of its raised cells (nn::kKitMinHeight), the plate's edge, which objects placed in the kit
/// do not cover. NaN when nothing is raised.
double KitTopHeight(const perception::Heightmap& kit_half);
/// Kit-half cells at least `recess` metres below the kit's top (all cells when nothing is raised).
cv::Mat RecessedCells(const perception::Heightmap& kit_half, double recess);
/// A hole as a field over the kit half: signed distance (metres) to the edge of the cells below
/// `level` that the kit encloses (low regions that reach the half's border are the table),
/// positive inside, CV_32FC1 on the kit half's grid.
cv::Mat HoleDistance(const perception::Heightmap& kit_half, double level, double pixel_size);

/// The W points (cell centres, metres) of the set cells of `mask`, a half's grid whose first
/// column is column `col0` of the workspace grid: an object's footprint for FitShape.
std::vector<Eigen::Vector2d> FootprintOf(const cv::Mat& mask, const geometry::Workspace& ws, int col0);

struct ShapeFit {
  bool valid = false;        ///< false when the footprint or the recess is empty.
  double theta = 0;          ///< the tool's turn (radians), refined.
  Eigen::Vector2d q = Eigen::Vector2d::Zero();  ///< where the pick point lands (W, metres), refined.
  double score = 0, planned_score = 0;  ///< mean saturated depth (metres); `score` less the change's cost.
  double fitted_score = 0;   ///< the planned turn's score after the refinement, before other turns are tried.
  double alternative_turn = 0, alternative_score = 0;  ///< the best other turn (radians, added to the plan's) and its score.
  bool turned = false;       ///< the other turn won.
  double floor = 0;          ///< metres: the floor of the hole aimed at.
  /// Cells of the hole the refined footprint lands in per footprint cell (0: it lands in none).
  double hole_to_footprint = 0;
  Json ToJson() const;
};

/// The best action near (theta, q) for a footprint picked at p: object point w lands at
/// q + R(theta) (w - p). `footprint` are W points (metres), `kit_half` the kit half of `ws`'s
/// heightmap. Grid search over shift and turn, then a finer one around the best. Invalid (no
/// change) when the plan leaves the kit half or aims at no enclosed hole.
ShapeFit FitShape(const std::vector<Eigen::Vector2d>& footprint, const Eigen::Vector2d& p, double theta, const Eigen::Vector2d& q,
                  const perception::Heightmap& kit_half, const geometry::Workspace& ws, const ShapeFitOptions& options = {});

}  // namespace form2fit::planning
