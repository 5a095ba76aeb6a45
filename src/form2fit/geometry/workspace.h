#pragma once
/// The tabletop workspace and its heightmap grid: the one place for pixel size, grid size and the
/// kit/object split (DESIGN.md, "Conventions").
///
/// Frames: world W has its origin at the centre of the table surface, +z up. The table/heightmap
/// frame T is W translated to the grid's corner (x_min, y_min, 0). Grid cell (row, col) covers
/// x in [x_min + col*s, x_min + (col+1)*s), y in [y_min + row*s, y_min + (row+1)*s): rows run along
/// +y, columns along +x. The kit half is columns [0, cols/2) (x < 0), the object half the rest.

#include <Eigen/Core>

#include "form2fit/common/json.h"
#include "form2fit/geometry/transform.h"

namespace form2fit::geometry {

/// Axis-aligned rectangle on the table, metres in W.
struct Rect2 {
  double x_min = 0, y_min = 0, x_max = 0, y_max = 0;
  double width() const { return x_max - x_min; }
  double height() const { return y_max - y_min; }
  Point2 center() const { return Point2((x_min + x_max) / 2, (y_min + y_max) / 2); }
  bool Contains(const Point2& p) const {
    return p.x() >= x_min && p.x() <= x_max && p.y() >= y_min && p.y() <= y_max;
  }
};

struct WorkspaceConfig {
  double pixel_size = 0.002;  ///< heightmap cell edge, metres.
  int rows = 360;             ///< cells along +y.
  int cols = 464;             ///< cells along +x; must be even (two halves).
  double max_height = 0.3;    ///< heights above this (metres) are clipped in the heightmap.
};

/// Rows and each half's columns of WorkspaceAtPixelSize's grids are multiples of this, so that
/// every network downsampling (1 to 8 cells per pixel) divides them, as it does the default's.
inline constexpr int kGridCellMultiple = 8;
/// The default grid's table (720 x 928 mm) at another cell edge: rows and each half's columns
/// rounded to the nearest multiple of kGridCellMultiple cells (3 mm: 240 x 304 cells, 720 x 912
/// mm). @throws InputError "--pixel-size-mm: ..." outside 0.5 to 10 mm.
WorkspaceConfig WorkspaceAtPixelSize(double pixel_size);
/// Same cells (size and count); max_height may differ.
bool SameGrid(const WorkspaceConfig& a, const WorkspaceConfig& b);
/// "360 x 464 cells of 2 mm", for messages.
std::string DescribeGrid(const WorkspaceConfig& config);
/// {"pixel_size_mm", "rows", "cols", "half_cols", "max_height_mm"}: how datasets and models
/// record their grid.
Json ToJson(const WorkspaceConfig& config);
/// Reads what ToJson writes ("max_height_mm" optional) and checks it as Workspace does.
/// @throws InputError "CONTEXT: FIELD: ..." naming the bad field.
WorkspaceConfig WorkspaceConfigFromJson(const JsonField& json);

/// The grid over the table, centred on W's origin. Cheap to copy.
class Workspace {
 public:
  /// @throws InputError if pixel_size <= 0, rows <= 0, cols <= 0 or cols odd.
  explicit Workspace(const WorkspaceConfig& config = {});

  const WorkspaceConfig& config() const { return config_; }
  int rows() const { return config_.rows; }
  int cols() const { return config_.cols; }
  int half_cols() const { return config_.cols / 2; }
  double pixel_size() const { return config_.pixel_size; }

  /// Whole table area covered by the grid, W.
  Rect2 bounds() const;
  /// Left half (x < 0): where kits lie.
  Rect2 kit_half() const;
  /// Right half (x >= 0): where loose objects lie.
  Rect2 object_half() const;

  /// Centre of cell (row, col) in W (z = 0).
  Point2 CellCenter(double row, double col) const;
  /// Continuous (row, col) of a point in W; the cell is floor() of each.
  Eigen::Vector2d CellOf(const Point2& p_W) const;

 private:
  WorkspaceConfig config_;
};

}  // namespace form2fit::geometry
