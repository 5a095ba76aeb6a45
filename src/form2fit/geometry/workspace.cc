#include "form2fit/geometry/workspace.h"

#include <fmt/format.h>

#include "form2fit/common/error.h"

namespace form2fit::geometry {

Workspace::Workspace(const WorkspaceConfig& config) : config_(config) {
  if (!(config.pixel_size > 0))
    throw InputError(fmt::format("workspace: pixel_size: must be > 0, got {}", config.pixel_size));
  if (config.rows <= 0) throw InputError(fmt::format("workspace: rows: must be > 0, got {}", config.rows));
  if (config.cols <= 0 || config.cols % 2)
    throw InputError(fmt::format("workspace: cols: must be even and > 0, got {}", config.cols));
  if (!(config.max_height > 0))
    throw InputError(fmt::format("workspace: max_height: must be > 0, got {}", config.max_height));
}

Rect2 Workspace::bounds() const {
  const double hw = config_.cols * config_.pixel_size / 2, hh = config_.rows * config_.pixel_size / 2;
  return Rect2{-hw, -hh, hw, hh};
}

Rect2 Workspace::kit_half() const {
  Rect2 b = bounds();
  b.x_max = 0;
  return b;
}

Rect2 Workspace::object_half() const {
  Rect2 b = bounds();
  b.x_min = 0;
  return b;
}

Point2 Workspace::CellCenter(double row, double col) const {
  const Rect2 b = bounds();
  return Point2(b.x_min + (col + 0.5) * config_.pixel_size, b.y_min + (row + 0.5) * config_.pixel_size);
}

Eigen::Vector2d Workspace::CellOf(const Point2& p_W) const {
  const Rect2 b = bounds();
  return Eigen::Vector2d((p_W.y() - b.y_min) / config_.pixel_size, (p_W.x() - b.x_min) / config_.pixel_size);
}

}  // namespace form2fit::geometry
