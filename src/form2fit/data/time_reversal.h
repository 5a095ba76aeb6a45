#pragma once
/// Labels for assembly from one disassembly step, by time reversal (paper, Sec. "Automatic Data
/// Collection Via Disassembly"): what the robot did to take an object out, read backwards, is what
/// it must do to put it in. Everything here comes from heightmaps and the executed action, as on a
/// real robot; no simulator ground truth.
///
/// Pixel coordinates are continuous (row, col) as Workspace::CellOf gives them (cell (r, c) spans
/// [r, r + 1) x [c, c + 1)), on the full grid unless a field says "half": kit-half coordinates
/// equal full ones, object-half columns are full columns minus half_cols. Rotations follow the suction tool: the object turns by theta about +z (counter-
/// clockwise seen from above) around the cup at p and the cup moves to q, so a point x of the
/// object ends at q + R(theta) (x - p) in (x, y), which is (col, row) on the grid.

#include <utility>
#include <vector>

#include <Eigen/Core>
#include <opencv2/core.hpp>

#include "form2fit/geometry/workspace.h"
#include "form2fit/perception/change_mask.h"
#include "form2fit/perception/heightmap.h"

namespace form2fit::data {

/// One successful disassembly pick-and-place as recorded.
struct DisassemblyStep {
  perception::Heightmap before;  ///< full heightmap before the pick.
  perception::Heightmap after;   ///< full heightmap after the place.
  Eigen::Vector2d p_rc;          ///< pick cell (row, col), kit half.
  Eigen::Vector2d q_rc;          ///< place cell (row, col), object half.
  double theta = 0;              ///< turn during the transfer, radians.
  std::vector<Eigen::Vector2d> failed_rc;  ///< suction attempts that did not seal before this pick.
};

/// A labelled point on a half heightmap.
struct PointLabel {
  Eigen::Vector2d rc;  ///< (row, col) in the half's own coordinates.
  bool positive = true;
};

/// A hole pixel and the object pixel it corresponds to.
struct Correspondence {
  Eigen::Vector2i hole_rc;    ///< kit half cell.
  Eigen::Vector2d object_rc;  ///< object half, continuous (its cell is the floor of each).
};

struct StepLabels {
  std::vector<PointLabel> suction_kit;  ///< on before's kit half: p positive, failed attempts negative.
  PointLabel suction_object;            ///< on after's object half: q, where the object now is.
  PointLabel place;                     ///< on after's kit half: p, the place just emptied.
  cv::Mat hole_mask;                    ///< kit half (rows x half_cols) CV_8UC1, 255 = hole.
  cv::Mat object_mask;                  ///< object half, 255 = the placed object.
  std::vector<Correspondence> correspondences;  ///< one per interior hole pixel (the mask less its
                                                ///< 4-connected rim) that maps onto object_mask.
  double theta = 0;                     ///< the rotation (kit to object), radians.
};

/// Where the object point at full-grid (row, col) `kit_rc` went: q + R(theta) (kit - p).
Eigen::Vector2d MapKitToObject(const Eigen::Vector2d& kit_rc, const Eigen::Vector2d& p_rc, const Eigen::Vector2d& q_rc, double theta);

/// Pixel correspondences of a step: each interior hole cell (the kit-half mask less its 4-connected
/// rim, which the object only partly covered) mapped by MapKitToObject, kept if it lands on the
/// object-half mask. `half_cols` converts between full and object-half columns.
std::vector<Correspondence> Correspondences(const cv::Mat& hole_mask, const cv::Mat& object_mask, const Eigen::Vector2d& p_rc,
                                            const Eigen::Vector2d& q_rc, double theta, int half_cols);

/// The labels of one step. @throws InputError if p is not in the kit half, q not in the object
/// half, or the heightmaps do not match the workspace grid.
StepLabels TimeReversalLabels(const DisassemblyStep& step, const geometry::Workspace& workspace,
                              const perception::ChangeMaskOptions& options = {});

}  // namespace form2fit::data
