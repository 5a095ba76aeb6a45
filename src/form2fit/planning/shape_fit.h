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
  /// upper layer) keeps the plan. It leaves a tight fit a little short of the middle of its
  /// clearance.
  double move_cost = 0.02;
  /// A hole that holds the planned footprint tightly (at least as many recess cells as footprint
  /// cells, fewer than tight_hole times as many) tells turns apart by its walls even where the
  /// outline is nearly symmetric (a hexagon's turns differ at six corners, a tenth of a
  /// millimetre of score): there a turn costs tight_turn_cost instead of move_cost, so the fit
  /// can take back the bin or so the descriptors miss such an outline by. Shifts keep
  /// move_cost (freeing them too cost the deodorants' tight lower holes). Both chosen on tuning
  /// seeds (docs/RESULTS.md, issue 13, seventeenth step).
  double tight_hole = 1.6;
  double tight_turn_cost = 0.002;
  /// The hole: the kit cells at most floor_tolerance above its floor, the floor_quantile of the
  /// kit heights under the planned footprint: what the object will rest on (a layered kit's lower
  /// hole stays apart from the cavity above it; an upper slot's floor is the tops of the objects
  /// it rests on).
  double floor_quantile = 0.5;
  double floor_tolerance = 0.003;
  /// Also try the other of `turns` evenly spaced turns (2: the half turn; 1: none) and take the
  /// best of them when its score beats the planned one's by turn_margin metres; the half turn
  /// (turns even) is refined on its own and needs half_turn_margin. Both margins lie above what
  /// the structured-light sensor's noise makes of a fit; they were chosen on tuning seeds
  /// (docs/RESULTS.md, issue 13, second step; the half turn's 0.1 -> 0.5 mm at the
  /// twenty-fifth, where every half turn the deodorants' fit took at 0.1 mm was wrong). An
  /// outline that fits both ways ties and keeps the plan's turn.
  int turns = 20;
  double turn_margin = 0.0005;
  double half_turn_margin = 0.0005;
  /// Other turns are tried only when the plan's fit scores below this fraction of `saturation`:
  /// a hole that does not hold the footprint tightly does not tell turns apart.
  double informative = 0.95;
  /// When > 0, other turns are tried only where the hole the refined footprint lands in (its
  /// connected recess) has at least this many cells per footprint cell (tried for the
  /// deodorants' upper layer, not kept: docs/RESULTS.md). 0: off (the default).
  double min_hole = 0;
  /// Other turns are tried only where that hole has fewer than this many cells per footprint
  /// cell: in a wider one (the deodorants' upper layer, where the recess is the gaps between and
  /// over the objects below, 1.9-3.8 cells per footprint cell) a turned footprint finds room
  /// anywhere, and every turn the fit took there was wrong (26 of 26, tuning seeds 11-16,
  /// docs/RESULTS.md, issue 13, nineteenth step). 0: no bound.
  double max_hole = 1.6;
};

/// A hole as a field over the kit half: signed distance (metres) to the edge of the cells below
/// `level` that the kit encloses (low regions that reach the half's border are the table),
/// positive inside, CV_32FC1 on the kit half's grid.
cv::Mat HoleDistance(const perception::Heightmap& kit_half, double level, double pixel_size);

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
  bool tight = false;        ///< the planned footprint's hole was tight: turns cost tight_turn_cost.
  Json ToJson() const;
};

/// The best action near (theta, q) for a footprint picked at p: object point w lands at
/// q + R(theta) (w - p). `footprint` are W points (metres), `kit_half` the kit half of `ws`'s
/// heightmap. Grid search over shift and turn, then a finer one around the best. Invalid (no
/// change) when the plan leaves the kit half or aims at no enclosed hole.
ShapeFit FitShape(const std::vector<Eigen::Vector2d>& footprint, const Eigen::Vector2d& p, double theta, const Eigen::Vector2d& q,
                  const perception::Heightmap& kit_half, const geometry::Workspace& ws, const ShapeFitOptions& options = {});

}  // namespace form2fit::planning
