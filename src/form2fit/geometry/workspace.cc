#include "form2fit/geometry/workspace.h"

#include <algorithm>
#include <cmath>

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

namespace {
constexpr double kMmPerMetre = 1000;
}  // namespace

WorkspaceConfig WorkspaceAtPixelSize(double pixel_size) {
  constexpr double kMin = 0.0005, kMax = 0.010;
  if (!(pixel_size >= kMin && pixel_size <= kMax))
    throw InputError(fmt::format("--pixel-size-mm: must be in [{}, {}], got {}", kMin * kMmPerMetre, kMax * kMmPerMetre, pixel_size * kMmPerMetre));
  const Workspace base;
  WorkspaceConfig out = base.config();
  out.pixel_size = pixel_size;
  auto cells = [&](double extent) { return kGridCellMultiple * std::max(1, static_cast<int>(std::lround(extent / pixel_size / kGridCellMultiple))); };
  out.rows = cells(base.rows() * base.pixel_size());
  out.cols = 2 * cells(base.half_cols() * base.pixel_size());
  return out;
}

bool SameGrid(const WorkspaceConfig& a, const WorkspaceConfig& b) {
  return a.rows == b.rows && a.cols == b.cols && std::abs(a.pixel_size - b.pixel_size) < 1e-9;
}

std::string DescribeGrid(const WorkspaceConfig& config) {
  return fmt::format("{} x {} cells of {} mm", config.rows, config.cols, config.pixel_size * kMmPerMetre);
}

Json ToJson(const WorkspaceConfig& config) {
  return {{"pixel_size_mm", config.pixel_size * kMmPerMetre},
          {"rows", config.rows},
          {"cols", config.cols},
          {"half_cols", config.cols / 2},
          {"max_height_mm", config.max_height * kMmPerMetre}};
}

WorkspaceConfig WorkspaceConfigFromJson(const JsonField& json) {
  json.ExpectObject();
  WorkspaceConfig config;
  config.pixel_size = json.At("pixel_size_mm").Number() / kMmPerMetre;
  config.rows = json.At("rows").Integer();
  config.cols = json.At("cols").Integer();
  if (json.Has("max_height_mm")) config.max_height = json.At("max_height_mm").Number() / kMmPerMetre;
  try {
    static_cast<void>(Workspace(config));
  } catch (const InputError& e) {
    json.Fail(e.what());
  }
  return config;
}

}  // namespace form2fit::geometry
