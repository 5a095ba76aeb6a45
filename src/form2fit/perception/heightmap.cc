#include "form2fit/perception/heightmap.h"

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <fstream>
#include <iterator>
#include <limits>
#include <tuple>
#include <utility>
#include <vector>

#include <fmt/format.h>
#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>

#include "form2fit/common/error.h"
#include "form2fit/perception/heightmap_shadows.h"
#include "form2fit/perception/image_io.h"
#include "form2fit/perception/vector_clones.h"

namespace form2fit::perception {
namespace {

constexpr double kMinPointHeight = -0.005;                         // points further below the table are noise; dropped.
constexpr float kEmpty = -std::numeric_limits<float>::infinity();  // cell no point reached.

// The maximum of (height, gray) pairs over cells i - radius .. i + radius of a line of `n`
// contiguous cells. Ties keep the first (lowest index) cell, so output is deterministic. Empty
// cells hold kEmpty and never win against a seen cell.
std::pair<float, uint8_t> LineMaxAt(const float* h, const uint8_t* g, int i, int n, int radius) {
  const int lo = std::max(0, i - radius), hi = std::min(n - 1, i + radius);
  float best = kEmpty;
  uint8_t best_gray = 0;
  for (int j = lo; j <= hi; ++j)
    if (h[j] > best) best = h[j], best_gray = g[j];
  return {best, best_gray};
}

constexpr int kFlyingReach = 4;  // pixels FlyingPixels looks along each way for present readings.

// One side of a pixel along a line: the first three present readings within kFlyingReach (0:
// none), `stride` floats apart in a zero-padded image.
struct Side {
  float z[3] = {0, 0, 0};
  Side(const float* p, std::ptrdiff_t stride) {
    for (int k = 1, n = 0; k <= kFlyingReach && n < 3; ++k)
      if (const float x = p[k * stride]; x > 0) z[n++] = x;
  }
  bool empty() const { return z[0] == 0; }
  /// The nearest reading where the next agrees within `tol` (a flat surface), else 0.
  float NearestLevel(float tol) const { return z[1] > 0 && std::abs(z[0] - z[1]) < tol ? z[0] : 0; }
  /// The side's surface: NearestLevel, else the next reading where the one after agrees and the
  /// nearest is more than 2 `tol` off it (the nearest flies too; on a curved ramp it is a slope
  /// away), else 0 (a ramp, or too little seen).
  float Level(float tol) const {
    if (const float level = NearestLevel(tol); level > 0) return level;
    if (z[2] > 0 && std::abs(z[1] - z[2]) < tol && std::abs(z[0] - z[1]) > 2 * tol) return z[1];
    return 0;
  }
};

// Whether depth d flies between sides l and r (FlyingPixels' rule).
inline bool Flies(const Side& l, const Side& r, float d, float step, float tol) {
  if (l.empty() || r.empty()) {  // beside a gap (a shadow, a steep wall): off the flat surface on the other side
    const float level = (l.empty() ? r : l).NearestLevel(tol);
    return level > 0 && std::abs(d - level) > 2 * tol;
  }
  // Within tolerance of both nearest readings: a surface (three readings in a row at one depth).
  if (std::abs(d - l.z[0]) < tol && std::abs(d - r.z[0]) < tol) return false;
  const float lv = l.Level(tol), rv = r.Level(tol);
  if (lv == 0 || rv == 0) return false;
  const float lo = std::min(lv, rv), hi = std::max(lv, rv);
  return hi - lo >= step && d > lo + tol && d < hi - tol;
}

// FlyingPixels' first pass on one image row of the zero-padded depth (`p` at the row's first
// pixel, `stride` floats per padded row): 1 where the rule could flag the pixel (a superset of
// it: a 4-neighbour without a reading, or along the row or the column the present readings
// within kFlyingReach spanning `step` and the pixel off a 4-neighbour there by `tol`), else 0.
// Plain loops over the row, one per offset, for the vectoriser: most pixels lie on smooth
// surfaces and leave here. `buffers` holds 4 x cols floats.
F2F_VECTOR_CLONES
void FlyingCandidatesRow(const float* __restrict p, std::ptrdiff_t stride, int cols, float step, float tol, float* __restrict buffers,
                         uint8_t* __restrict out) {
  constexpr float kInf = std::numeric_limits<float>::infinity();
  float* __restrict hmax = buffers;
  float* __restrict hmin = buffers + cols;
  float* __restrict vmax = buffers + 2 * cols;
  float* __restrict vmin = buffers + 3 * cols;
  for (int u = 0; u < cols; ++u) hmax[u] = vmax[u] = p[u], hmin[u] = vmin[u] = p[u] > 0 ? p[u] : kInf;
  for (int k = 1; k <= kFlyingReach; ++k) {
    const float* __restrict left = p - k;
    const float* __restrict right = p + k;
    const float* __restrict up = p - k * stride;
    const float* __restrict down = p + k * stride;
    for (int u = 0; u < cols; ++u) {
      hmax[u] = std::max(hmax[u], std::max(left[u], right[u]));
      hmin[u] = std::min(hmin[u], std::min(left[u] > 0 ? left[u] : kInf, right[u] > 0 ? right[u] : kInf));
      vmax[u] = std::max(vmax[u], std::max(up[u], down[u]));
      vmin[u] = std::min(vmin[u], std::min(up[u] > 0 ? up[u] : kInf, down[u] > 0 ? down[u] : kInf));
    }
  }
  const float* __restrict up = p - stride;
  const float* __restrict down = p + stride;
  for (int u = 0; u < cols; ++u) {
    const float d = p[u], l = p[u - 1], r = p[u + 1], a = up[u], b = down[u];
    const bool gap = (l == 0) | (r == 0) | (a == 0) | (b == 0);
    const bool h = (hmax[u] - hmin[u] >= step) & ((std::abs(l - d) >= tol) | (std::abs(r - d) >= tol));
    const bool v = (vmax[u] - vmin[u] >= step) & ((std::abs(a - d) >= tol) | (std::abs(b - d) >= tol));
    out[u] = static_cast<uint8_t>((d > 0) & (gap | h | v));
  }
}

}  // namespace

cv::Mat FlyingPixels(const cv::Mat& depth, double step, double tolerance) {
  if (depth.type() != CV_32FC1) throw InputError("FlyingPixels: depth must be CV_32FC1 metres");
  if (!(step > 4 * tolerance && tolerance > 0))
    throw InputError(fmt::format("FlyingPixels: step {} m must exceed 4 x tolerance {} m > 0", step, tolerance));
  // Zero padding (no reading) of kFlyingReach all round: every look along a line stays inside.
  cv::Mat padded;
  cv::copyMakeBorder(depth, padded, kFlyingReach, kFlyingReach, kFlyingReach, kFlyingReach, cv::BORDER_CONSTANT, cv::Scalar(0));
  const std::ptrdiff_t stride = static_cast<std::ptrdiff_t>(padded.step1());
  const float st = static_cast<float>(step), tol = static_cast<float>(tolerance);
  cv::Mat out = cv::Mat::zeros(depth.size(), CV_8UC1);
  std::vector<uint8_t> candidate(depth.cols);
  std::vector<float> buffers(4 * static_cast<size_t>(depth.cols));
  for (int v = 0; v < depth.rows; ++v) {
    const float* p = padded.ptr<float>(v + kFlyingReach) + kFlyingReach;
    FlyingCandidatesRow(p, stride, depth.cols, st, tol, buffers.data(), candidate.data());
    uint8_t* o = out.ptr<uint8_t>(v);
    for (int u = 0; u < depth.cols; ++u) {
      if (!candidate[u]) continue;
      const float* c = p + u;
      if (Flies(Side(c, -1), Side(c, 1), c[0], st, tol) || Flies(Side(c, -stride), Side(c, stride), c[0], st, tol)) o[u] = 255;
    }
  }
  return out;
}

Heightmap Heightmap::Columns(int col0, int ncols) const {
  if (col0 < 0 || ncols < 0 || col0 + ncols > cols())
    throw InputError(fmt::format("Heightmap::Columns: columns [{}, {}) outside [0, {})", col0, col0 + ncols, cols()));
  if (height.size() != gray.size())
    throw InputError(fmt::format("Heightmap::Columns: height {}x{} and gray {}x{} differ", height.cols, height.rows, gray.cols, gray.rows));
  const cv::Range all = cv::Range::all(), range(col0, col0 + ncols);
  return Heightmap{gray(all, range).clone(), height(all, range).clone()};
}

void HeightmapOptions::Validate() const {
  if (fill_radius < 0 || fill_radius > 20) throw InputError(fmt::format("--fill-radius: must be in [0, 20], got {}", fill_radius));
  if (!(shadow_reach >= 0 && shadow_reach <= 0.5))
    throw InputError(fmt::format("--shadow-reach-mm: must be in [0, 500], got {}", shadow_reach * 1e3));
  if (!(flying_pixel_tolerance > 0)) throw InputError(fmt::format("flying_pixel_tolerance: must be > 0, got {}", flying_pixel_tolerance));
  if (!(flying_pixel_step == 0 || (flying_pixel_step > 4 * flying_pixel_tolerance && flying_pixel_step <= 1.0)))
    throw InputError(fmt::format("--flying-pixel-step-mm: must be 0 (off) or in ({}, 1000], got {}", 4 * flying_pixel_tolerance * 1e3,
                                 flying_pixel_step * 1e3));
}

Heightmap ComputeHeightmap(const RgbdFrame& frame, const geometry::Workspace& workspace, const HeightmapOptions& options) {
  frame.Validate("ComputeHeightmap: frame");
  options.Validate();
  const cv::Mat flying =
      options.flying_pixel_step > 0 ? FlyingPixels(frame.depth, options.flying_pixel_step, options.flying_pixel_tolerance) : cv::Mat();

  const int rows = workspace.rows(), cols = workspace.cols();
  const double s = workspace.pixel_size();
  const float max_height = static_cast<float>(workspace.config().max_height);
  const geometry::Rect2 bounds = workspace.bounds();
  const PinholeCamera& cam = frame.camera;

  // p_W = X_WC * Unproject(u, v, z) = z * (a_u R.col(0) + b_v R.col(1) + R.col(2)) + t, with
  // a_u = (u - cx) / fx and b_v = (v - cy) / fy. Workspace::CellOf is affine too:
  // (row, col) = ((y - y_min) / s, (x - x_min) / s). Folding both, each pixel costs
  //   col_f = z * (col_u[u] + col_v) + col_0,  row_f = z * (row_u[u] + row_v) + row_0,
  //   h     = z * (h_u[u]   + h_v)   + t.z,
  // with the per-column terms precomputed once and the per-row terms once per image row.
  const Eigen::Matrix3d R = frame.X_WC.linear();
  const Eigen::Vector3d t = frame.X_WC.translation();
  std::vector<double> col_u(cam.width), row_u(cam.width), h_u(cam.width);
  for (int u = 0; u < cam.width; ++u) {
    const double a = (u - cam.cx) / cam.fx;
    col_u[u] = a * R(0, 0) / s;
    row_u[u] = a * R(1, 0) / s;
    h_u[u] = a * R(2, 0);
  }
  const double col_0 = (t.x() - bounds.x_min) / s, row_0 = (t.y() - bounds.y_min) / s;

  // Highest point per cell and its intensity, accumulated straight into the output (freshly
  // allocated, so continuous); kEmpty marks cells no point reached until the end.
  Heightmap hm;
  hm.gray.create(rows, cols, CV_8UC1);
  hm.height.create(rows, cols, CV_32FC1);
  F2F_CHECK(hm.gray.isContinuous() && hm.height.isContinuous(), "fresh heightmap buffers are continuous");
  hm.gray.setTo(0);
  hm.height.setTo(kEmpty);
  const size_t num_cells = static_cast<size_t>(rows) * cols;
  float* best = hm.height.ptr<float>();
  uint8_t* best_gray = hm.gray.ptr<uint8_t>();
  const int width = cam.width, height = cam.height;
  const double cols_d = cols, rows_d = rows, t_z = t.z();
  for (int v = 0; v < height; ++v) {
    const double b = (v - cam.cy) / cam.fy;
    const double col_v = (b * R(0, 1) + R(0, 2)) / s;
    const double row_v = (b * R(1, 1) + R(1, 2)) / s;
    const double h_v = b * R(2, 1) + R(2, 2);
    const float* depth_row = frame.depth.ptr<float>(v);
    const uint8_t* gray_row = frame.intensity.ptr<uint8_t>(v);
    const uint8_t* flying_row = flying.empty() ? nullptr : flying.ptr<uint8_t>(v);
    for (int u = 0; u < width; ++u) {
      const double z = depth_row[u];
      if (!(z > 0) || (flying_row && flying_row[u])) continue;  // dropout, or a flying pixel
      const double h = z * (h_u[u] + h_v) + t_z;
      if (h < kMinPointHeight) continue;
      const double col_f = z * (col_u[u] + col_v) + col_0;
      const double row_f = z * (row_u[u] + row_v) + row_0;
      if (!(col_f >= 0 && col_f < cols_d && row_f >= 0 && row_f < rows_d)) continue;
      const size_t cell = static_cast<size_t>(row_f) * cols + static_cast<size_t>(col_f);
      // Branchless max: with sensor noise, "higher than the cell so far" is a coin flip.
      const float hf = static_cast<float>(h), old = best[cell];
      const uint8_t old_gray = best_gray[cell];
      const uint8_t take = static_cast<uint8_t>(-static_cast<int>(hf > old));  // 0xff or 0
      best[cell] = std::max(old, hf);
      best_gray[cell] = static_cast<uint8_t>(old_gray ^ ((old_gray ^ gray_row[u]) & take));
    }
  }
  bool any_empty = false;
  for (size_t cell = 0; cell < num_cells; ++cell) {
    if (best[cell] == kEmpty)
      any_empty = true;
    else
      best[cell] = std::clamp(best[cell], 0.0f, max_height);
  }

  // Fill cells no point reached. Holes come from two sources: sensor dropout (most often at depth
  // edges, i.e. object outlines) and occlusion: with a perspective camera the table just beyond an
  // object's side that faces away from the camera is hidden behind the object's top. The fill
  // takes the lowest (default) or the highest seen cell within fill_radius (Chebyshev distance, a
  // square window); only originally seen cells feed it. Lowest gives an occlusion shadow the
  // height of the surface it hides, so objects keep their size; dropout inside an object's top is
  // still filled with the top. Highest is an upper envelope (objects grow by up to fill_radius
  // cells into their shadow, cavities look narrower on their hidden side). The machinery below
  // takes maxima; the lowest fill runs it on negated heights. A triangulating sensor's shadow in
  // a deep cavity is longer than the window: the lowest fill then also considers the seen cell
  // at the shadow's far end (ShadowEnds), which is the floor it hides.
  const bool lowest = options.fill == HeightmapFill::kLowest;
  // The sensor's second viewpoint, whose shadows the lowest fill may follow to their far end
  // (HeightmapOptions::shadow_reach); `lit` marks the seen cells before any fill, `seen` their
  // heights (not negated).
  cv::Mat lit, seen;
  std::optional<ShadowEnds> shadow_ends;
  if (lowest && options.fill_radius > 0 && options.shadow_reach > 0 && any_empty && frame.sensor && frame.sensor->baseline > 0) {
    seen = hm.height.clone();
    lit.create(rows, cols, CV_8UC1);
    uint8_t* l = lit.ptr<uint8_t>();
    for (size_t cell = 0; cell < num_cells; ++cell) l[cell] = best[cell] != kEmpty;
    shadow_ends.emplace(seen, lit, workspace.CellCenter(0, 0), s, SecondViewpoint(frame.X_WC, frame.sensor->baseline),
                        options.shadow_reach);
  }
  if (lowest && options.fill_radius > 0 && any_empty)
    for (size_t cell = 0; cell < num_cells; ++cell)
      if (best[cell] != kEmpty) best[cell] = -best[cell];
  if (options.fill_radius > 0 && any_empty) {
    // Separable: the max over the square window is the max over its rows of each row's max over
    // the window's columns. Those row maxima are computed only where an empty cell's window needs
    // them (holes are a few percent of the cells, under a noisy sensor in nearly every row) and
    // kept for the neighbouring empty cells. All fills are computed before any is written, so
    // filled cells feed no other cell.
    const int radius = options.fill_radius;
    thread_local std::vector<float> row_max;
    thread_local std::vector<uint8_t> row_max_gray, known;
    row_max.resize(num_cells);
    row_max_gray.resize(num_cells);
    known.assign(num_cells, 0);
    struct Fill {
      size_t cell;
      float height;
      uint8_t gray;
    };
    std::vector<Fill> fills;
    for (size_t cell = 0; cell < num_cells; ++cell) {
      if (best[cell] != kEmpty) continue;
      const int r = static_cast<int>(cell / cols), c = static_cast<int>(cell % cols);
      Fill fill{cell, kEmpty, 0};
      for (int j = std::max(0, r - radius); j <= std::min(rows - 1, r + radius); ++j) {
        const size_t at = static_cast<size_t>(j) * cols + c;
        if (!known[at]) {
          std::tie(row_max[at], row_max_gray[at]) = LineMaxAt(best + at - c, best_gray + at - c, c, cols, radius);
          known[at] = 1;
        }
        if (row_max[at] > fill.height) fill.height = row_max[at], fill.gray = row_max_gray[at];
      }
      if (shadow_ends)
        if (const auto end = shadow_ends->At(r, c)) {
          const size_t at = static_cast<size_t>(end->y) * cols + end->x;
          if (best[at] > fill.height) fill.height = best[at], fill.gray = best_gray[at];  // negated: higher is lower
        }
      fills.push_back(fill);
    }
    for (const Fill& fill : fills) best[fill.cell] = fill.height, best_gray[fill.cell] = fill.gray;
  }

  // Cells still empty: never seen, no seen neighbour. Their gray is already 0.
  const bool negated = lowest && options.fill_radius > 0 && any_empty;
  for (size_t cell = 0; cell < num_cells; ++cell) best[cell] = best[cell] == kEmpty ? 0.0f : (negated ? -best[cell] : best[cell]);
  return hm;
}

Heightmap KitHalf(const Heightmap& full, const geometry::Workspace& workspace) {
  if (full.rows() != workspace.rows() || full.cols() != workspace.cols())
    throw InputError(fmt::format("KitHalf: heightmap {}x{} (cols x rows) does not match workspace {}x{}", full.cols(), full.rows(),
                                 workspace.cols(), workspace.rows()));
  return full.Columns(0, workspace.half_cols());
}

Eigen::Vector3d SurfacePoint(const Heightmap& hm, const geometry::Workspace& ws, const Eigen::Vector2d& rc) {
  const int r = std::clamp(static_cast<int>(rc.x()), 0, ws.rows() - 1), c = std::clamp(static_cast<int>(rc.y()), 0, ws.cols() - 1);
  const geometry::Point2 xy = ws.CellCenter(r, c);
  // The cell's centre is (r + 0.5, c + 0.5); move to the continuous point.
  const double dx = (rc.y() - (c + 0.5)) * ws.pixel_size(), dy = (rc.x() - (r + 0.5)) * ws.pixel_size();
  return Eigen::Vector3d(xy.x() + dx, xy.y() + dy, hm.height.at<float>(r, c));
}

Heightmap ObjectHalf(const Heightmap& full, const geometry::Workspace& workspace) {
  if (full.rows() != workspace.rows() || full.cols() != workspace.cols())
    throw InputError(fmt::format("ObjectHalf: heightmap {}x{} (cols x rows) does not match workspace {}x{}", full.cols(), full.rows(),
                                 workspace.cols(), workspace.rows()));
  return full.Columns(workspace.half_cols(), workspace.cols() - workspace.half_cols());
}

namespace {

std::filesystem::path DepthPngPath(const std::filesystem::path& dir, const std::string& prefix) { return dir / (prefix + "_depth.png"); }
std::filesystem::path DepthUnitPath(const std::filesystem::path& dir, const std::string& prefix) { return dir / (prefix + "_depth.json"); }

/// @throws InputError naming the file each channel goes to if a channel has the wrong type or size.
void CheckChannels(const Heightmap& hm, const std::filesystem::path& gray_path, const std::filesystem::path& depth_path) {
  if (hm.gray.type() != CV_8UC1 || hm.gray.empty())
    throw InputError(fmt::format("{}: gray must be a non-empty 8-bit single-channel image", gray_path.string()));
  if (hm.height.type() != CV_32FC1 || hm.height.size() != hm.gray.size())
    throw InputError(fmt::format("{}: height must be 32-bit float single-channel and {}x{} like gray, got {}x{}", depth_path.string(),
                                 hm.gray.cols, hm.gray.rows, hm.height.cols, hm.height.rows));
}

}  // namespace

Heightmap QuantiseHeightmap(const Heightmap& hm, const std::filesystem::path& depth_path) {
  CheckChannels(hm, depth_path, depth_path);
  Heightmap out;
  out.gray = hm.gray.clone();
  out.height = PngCountsToMetres(MetresToPngCounts(hm.height, kDepthUnit, depth_path, "height", false), kDepthUnit);
  return out;
}

void WriteHeightmap(const std::filesystem::path& dir, const std::string& prefix, const Heightmap& hm) {
  const std::filesystem::path gray_path = dir / (prefix + "_gray.png");
  const std::filesystem::path depth_path = DepthPngPath(dir, prefix);
  CheckChannels(hm, gray_path, depth_path);
  const cv::Mat height_counts = MetresToPngCounts(hm.height, kDepthUnit, depth_path, "height", false);
  std::error_code ec;
  std::filesystem::create_directories(dir, ec);
  if (ec) throw InputError(fmt::format("{}: cannot create directory: {}", dir.string(), ec.message()));
  // The unit first: a run killed before the PNG leaves a missing PNG (an error on read), never a
  // 0.1 mm PNG without its unit file, which would read as millimetres.
  WriteJsonFile(DepthUnitPath(dir, prefix),
                {{kDepthUnitKey, kDepthUnit},
                 {"encoding", fmt::format("{}: uint16 height above the table in counts of depth_unit_m metres; {}: 8-bit gray",
                                          depth_path.filename().string(), gray_path.filename().string())}});
  WritePngFile(gray_path, hm.gray);
  WritePngFile(depth_path, height_counts);
}

Heightmap ReadHeightmap(const std::filesystem::path& dir, const std::string& prefix) {
  const std::filesystem::path gray_path = dir / (prefix + "_gray.png");
  const std::filesystem::path depth_path = DepthPngPath(dir, prefix);
  const std::filesystem::path unit_path = DepthUnitPath(dir, prefix);
  Heightmap hm;
  hm.gray = ReadPngFile(gray_path);
  if (hm.gray.type() != CV_8UC1) throw InputError(fmt::format("{}: expected 8-bit single channel PNG", gray_path.string()));
  const cv::Mat height_counts = ReadPngFile(depth_path);
  if (height_counts.type() != CV_16UC1) throw InputError(fmt::format("{}: expected 16-bit single channel PNG", depth_path.string()));
  if (height_counts.size() != hm.gray.size())
    throw InputError(fmt::format("{}: size {}x{} does not match {} size {}x{}", depth_path.string(), height_counts.cols, height_counts.rows,
                                 gray_path.string(), hm.gray.cols, hm.gray.rows));
  // Heightmaps written before the unit file existed are whole millimetres.
  double unit = kLegacyDepthUnit;
  if (std::filesystem::exists(unit_path)) {
    const Json json = ReadJsonFile(unit_path);
    const JsonField root(json, unit_path.string(), "");
    root.ExpectObject();
    unit = DepthUnitFromJson(root);
  }
  hm.height = PngCountsToMetres(height_counts, unit);
  return hm;
}

}  // namespace form2fit::perception
