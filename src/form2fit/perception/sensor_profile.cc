#include "form2fit/perception/sensor_profile.h"

#include <algorithm>
#include <filesystem>
#include <cmath>
#include <cstring>
#include <limits>
#include <set>

#include <fmt/format.h>
#include <opencv2/imgproc.hpp>

#include "form2fit/common/error.h"
#include "form2fit/perception/pinhole_camera.h"
#include "form2fit/perception/vector_clones.h"

namespace form2fit::perception {
namespace {

constexpr double kMm = 1e-3;
constexpr double kDeg = M_PI / 180;
/// A pixel is in shadow when a pixel nearer the projector maps past it by more than this
/// (projector pixels): keeps rounding from shadowing a plane seen edge-on.
constexpr double kShadowTolerance = 1e-3;

/// Per-pixel flags of the error model, computed on the ideal depth before any change.
constexpr uint8_t kShadow = 1, kOblique = 2, kStep = 4;

/// The per-pixel loops below are compiled twice, for the x86-64 baseline and for AVX2
/// (F2F_VECTOR_CLONES, vector_clones.h): the error model runs on every simulated frame, and AVX2
/// doubles the vector width of the build's baseline.

/// Per-pixel randomness fast enough for a 616k-pixel frame in a few milliseconds, counter-based:
/// a pixel's bits are a hash of (frame seed, stream, pixel index), so the loops carry no
/// generator state from pixel to pixel (no chain to wait on, any order gives the same frame), and
/// they vectorise: the hash is 32-bit (no 64-bit vector multiply), and normals need no table
/// lookup (vector gathers; dropping a 4096-entry table took a sixth off the error model).
class PixelNoise {
 public:
  explicit PixelNoise(Rng& rng) : seed_(uint32_t(rng())) {}
  /// 32 well-mixed bits for pixel `index` of stream `stream` (< kStreams): a Weyl step of the
  /// counter, then the MurmurHash3 finaliser.
  uint32_t Bits(uint32_t index, uint32_t stream) const {
    uint32_t z = (index * kStreams + stream) * 0x9E3779B9u + seed_;
    z = (z ^ (z >> 16)) * 0x85EBCA6Bu;
    z = (z ^ (z >> 13)) * 0xC2B2AE35u;
    return z ^ (z >> 16);
  }
  /// A standard normal for pixel `index` from streams `stream` .. `stream + kHashes - 1`: the sum
  /// of their 4 kHashes bytes, standardised (Irwin-Hall with n = 4 kHashes uniforms of 256 values:
  /// mean 127.5 n, variance n (256^2 - 1) / 12). With two hashes (n = 8) the quantiles are within
  /// 1.5% of the normal's out to 2 sigma and 4% at 3 sigma, bounded at 4.9 sigma; one hash
  /// (n = 4) is bounded at 3.5 sigma.
  template <int kHashes>
  float Normal(uint32_t index, uint32_t stream) const {
    constexpr float kN = 4.0f * kHashes, kMean = 127.5f * kN;
    const float inv_sigma = 1.0f / std::sqrt(kN * (65536.0f - 1.0f) / 12.0f);
    uint32_t sum = 0;
    for (int k = 0; k < kHashes; ++k) sum += ByteSum(Bits(index, stream + k));
    return (float(sum) - kMean) * inv_sigma;
  }
  /// A uniform number in [0, 1) from the high 24 bits of `bits`.
  static float Unit(uint32_t bits) { return float(bits >> 8) * (1.0f / 16777216.0f); }

  /// The streams of Bits: independent numbers for one pixel. The depth normal takes two hashes,
  /// the intensity's one (its noise is a couple of grey levels, rounded to whole ones).
  static constexpr uint32_t kDepth = 0, kDropout = 2, kFlying = 3, kFlyingDepth = 4, kIntensity = 5, kStreams = 6;
  static constexpr int kDepthHashes = 2, kIntensityHashes = 1;

 private:
  /// The sum of the four bytes of `w`.
  static uint32_t ByteSum(uint32_t w) {
    const uint32_t pairs = (w & 0x00FF00FFu) + ((w >> 8) & 0x00FF00FFu);
    return (pairs & 0xFFFFu) + (pairs >> 16);
  }

  uint32_t seed_;
};

/// Depth noise and random dropout on one row, where `z` already holds any flying pixel: pixels
/// without a reading stay as they are, shadowed or oblique ones (`flags`) and dropped ones read 0.
F2F_VECTOR_CLONES
void NoiseDepthRow(float* __restrict z, const uint8_t* __restrict flags, int cols, uint32_t row0, const PixelNoise& noise, float sigma_scale, float dropout) {
  for (int u = 0; u < cols; ++u) {
    const uint32_t i = row0 + uint32_t(u);
    const float z0 = z[u];
    const float noisy = std::max(0.0f, z0 + sigma_scale * z0 * z0 * noise.Normal<PixelNoise::kDepthHashes>(i, PixelNoise::kDepth));
    const int lost = ((flags[u] & (kShadow | kOblique)) != 0) | (PixelNoise::Unit(noise.Bits(i, PixelNoise::kDropout)) < dropout);
    z[u] = z0 <= 0 ? z0 : lost ? 0.0f : noisy;
  }
}

/// Gaussian intensity noise on one row, rounded and clamped to 0..255.
F2F_VECTOR_CLONES
void NoiseIntensityRow(uint8_t* __restrict intensity, int cols, uint32_t row0, const PixelNoise& noise, float sigma) {
  for (int u = 0; u < cols; ++u) {
    const float n = noise.Normal<PixelNoise::kIntensityHashes>(row0 + uint32_t(u), PixelNoise::kIntensity);
    intensity[u] = uint8_t(std::clamp(float(intensity[u]) + sigma * n + 0.5f, 0.0f, 255.0f));
  }
}

/// Calls fn(u) for each u < n with flags[u] & mask, in order, reading eight flags at a time: the
/// flagged pixels (depth steps) are a few per row.
template <class Fn>
void ForEachFlagged(const uint8_t* flags, int n, uint8_t mask, Fn fn) {
  const uint64_t wide = mask * 0x0101010101010101ULL;
  int u = 0;
  for (; u + 8 <= n; u += 8) {
    uint64_t word;
    std::memcpy(&word, flags + u, 8);
    if (!(word & wide)) continue;
    for (int k = 0; k < 8; ++k)
      if (flags[u + k] & mask) fn(u + k);
  }
  for (; u < n; ++u)
    if (flags[u] & mask) fn(u);
}

/// The viewpoint's column of every pixel of one row, sign-adjusted so that the scan below looks for
/// a column above the lowest one seen: s (u - fb / z), with s the sign of the baseline; NaN
/// where there is no reading (it is never above anything and changes no minimum).
F2F_VECTOR_CLONES
void ViewpointColumns(const float* __restrict z, int cols, float fb, float sign, float* __restrict x) {
  for (int u = 0; u < cols; ++u) x[u] = z[u] > 0 ? sign * (float(u) - fb / z[u]) : std::numeric_limits<float>::quiet_NaN();
}

/// Marks kShadow where the other viewpoint (baseline along +x_C) cannot see, for a rectified
/// pair: the viewpoint's column of pixel u is x = u - fx b / z; a surface nearer to it (smaller z)
/// maps further towards -x for b > 0, so u is hidden when some pixel on its far side maps past it.
/// `flags` must be all zero: the marks are stored, not added.
void MarkShadows(const cv::Mat& depth, double fx, double baseline, cv::Mat& flags) {
  if (baseline == 0) return;
  // Single precision: x spans a few hundred pixels, so its rounding (1e-4 px) is far below the
  // tolerance. For b < 0 the columns are negated and the scan runs the other way, so one rule
  // serves both signs.
  const float fb = float(fx * baseline), tolerance = float(kShadowTolerance), sign = baseline > 0 ? 1.0f : -1.0f;
  const int cols = depth.cols, first = baseline > 0 ? cols - 1 : 0, step = baseline > 0 ? -1 : 1;
  constexpr int kRows = 8;  // rows scanned together: their running minima are independent chains
  thread_local cv::Mat x;
  x.create(kRows, cols, CV_32FC1);
  for (int v0 = 0; v0 < depth.rows; v0 += kRows) {
    const int rows = std::min(kRows, depth.rows - v0);
    const float* xr[kRows];
    uint8_t* s[kRows];
    float lowest[kRows];
    for (int r = 0; r < kRows; ++r) {
      // A short last block repeats its last row: the same marks twice, harmless.
      const int last = std::min(r, rows - 1);
      s[r] = flags.ptr<uint8_t>(v0 + last);
      xr[r] = x.ptr<float>(last);
      lowest[r] = std::numeric_limits<float>::infinity();
      if (r < rows) ViewpointColumns(depth.ptr<float>(v0 + r), cols, fb, sign, x.ptr<float>(r));
    }
    for (int k = 0, u = first; k < cols; ++k, u += step)
      for (int r = 0; r < kRows; ++r) {
        const float xu = xr[r][u];
        s[r][u] = uint8_t((xu > lowest[r] + tolerance) * kShadow);
        lowest[r] = std::min(lowest[r], xu);  // keeps lowest[r] where xu is NaN
      }
  }
}

/// Depth steps: kStep where a 4-neighbour is more than `step` away, with that (furthest)
/// neighbour's depth in `partner` (read only there); kOblique where the surface is seen too
/// obliquely (normal over the four neighbours, only where none of them is across a step). Added
/// to `flags`.
F2F_VECTOR_CLONES
void MarkStepsAndIncidence(const cv::Mat& depth, const PinholeCamera& cam, double step, double max_incidence, cv::Mat& flags,
                           cv::Mat& partner) {
  const int incidence = max_incidence < M_PI / 2;
  const float min_cos2 = float(std::cos(max_incidence) * std::cos(max_incidence));
  const float fx = float(cam.fx), fy = float(cam.fy), ifx = float(1 / cam.fx), ify = float(1 / cam.fy), cx = float(cam.cx), cy = float(cam.cy);
  const float fstep = float(step);
  const int cols = depth.cols;  // a local bound: the vectoriser must know the trip count
  for (int v = 1; v + 1 < depth.rows; ++v) {
    const float* up = depth.ptr<float>(v - 1);
    const float* row = depth.ptr<float>(v);
    const float* down = depth.ptr<float>(v + 1);
    float* p = partner.ptr<float>(v);
    uint8_t* o = flags.ptr<uint8_t>(v);
    // Branch-free, so that the compiler vectorises the row (this file is built with -O3).
    for (int u = 1; u + 1 < cols; ++u) {
      const float z = row[u], l = row[u - 1], r = row[u + 1], a = up[u], b = down[u];
      // The furthest valid neighbour, the first of equals in the order l, r, a, b.
      const float dl = l > 0 ? std::fabs(l - z) : 0, dr = r > 0 ? std::fabs(r - z) : 0;
      const float da = a > 0 ? std::fabs(a - z) : 0, db = b > 0 ? std::fabs(b - z) : 0;
      float worst = 0, across = 0;
      across = dl > worst ? l : across, worst = dl > worst ? dl : worst;
      across = dr > worst ? r : across, worst = dr > worst ? dr : worst;
      across = da > worst ? a : across, worst = da > worst ? da : worst;
      across = db > worst ? b : across, worst = db > worst ? db : worst;
      // Bitwise, not logical, conjunctions: no control flow, so the loop vectorises.
      const int is_step = (z > 0) & (worst > fstep);
      const int all_valid = (l > 0) & (r > 0) & (a > 0) & (b > 0);
      // The normal is the cross product of the central differences of the back-projected points
      // X = z q, with q = (rx, ry, 1) the pixel's ray. The neighbours' rays are q +- (1/fx, 0, 0)
      // and q +- (0, 1/fy, 0), so the differences are (r - l) q + (r + l) (1/fx, 0, 0) and
      // (b - a) q + (b + a) (0, 1/fy, 0); their product times fx fy is (nx, ny, nz) below, and
      // its dot with q is (r + l)(b + a).
      const float rx = (u - cx) * ifx, ry = (v - cy) * ify;  // viewing ray (z = 1)
      const float sx = r + l, sy = b + a;
      const float nx = -(r - l) * sy * fx, ny = -sx * (b - a) * fy;
      const float nz = sx * sy - nx * rx - ny * ry;
      const float dot = sx * sy;
      const float norms2 = (nx * nx + ny * ny + nz * nz) * (rx * rx + ry * ry + 1);
      const int oblique = incidence & (z > 0) & (is_step ^ 1) & all_valid & (norms2 > 0) & (dot * dot < min_cos2 * norms2);
      p[u] = across;
      o[u] |= uint8_t(is_step * kStep + oblique * kOblique);
    }
  }
}

}  // namespace

void SensorProfile::Validate(const std::string& context) const {
  ProblemList problems(context);
  auto in = [&](const char* field, double value, double lo, double hi, double scale, const char* unit) {
    if (!(std::isfinite(value) && value >= lo && value <= hi))
      problems.Add(field, fmt::format("must be in [{}, {}]{}, got {}", lo * scale, hi * scale, unit, value * scale));
  };
  in("depth_noise_mm", depth_noise, 0, 0.05, 1 / kMm, " mm");
  if (!(std::isfinite(depth_noise_distance) && depth_noise_distance > 0 && depth_noise_distance <= 100))
    problems.Add("depth_noise_distance_m", fmt::format("must be in (0, 100] m, got {}", depth_noise_distance));
  in("dropout", dropout, 0, 0.99, 1, "");
  in("baseline_mm", baseline, -2, 2, 1 / kMm, " mm");
  if (!(std::isfinite(max_incidence) && max_incidence > 0 && max_incidence <= M_PI / 2 + 1e-12))
    problems.Add("max_incidence_deg", fmt::format("must be in (0, 90] deg, got {}", max_incidence / kDeg));
  if (!(std::isfinite(edge_step) && edge_step > 0 && edge_step <= 1))
    problems.Add("edge_step_mm", fmt::format("must be in (0, 1000] mm, got {}", edge_step / kMm));
  in("flying_pixels", flying_pixels, 0, 1, 1, "");
  if (edge_spread < 0 || edge_spread > 20) problems.Add("edge_spread_px", fmt::format("must be in [0, 20] pixels, got {}", edge_spread));
  in("intensity_noise", intensity_noise, 0, 100, 1, "");
  in("extrinsic_translation_mm", extrinsic_translation, 0, 0.05, 1 / kMm, " mm");
  in("extrinsic_rotation_deg", extrinsic_rotation, 0, 10 * kDeg, 1 / kDeg, " deg");
  problems.ThrowIfAny();
}

bool SensorProfile::IsIdeal() const {
  return depth_noise == 0 && dropout == 0 && baseline == 0 && max_incidence >= M_PI / 2 && flying_pixels == 0 && edge_spread == 0 &&
         intensity_noise == 0 && extrinsic_translation == 0 && extrinsic_rotation == 0;
}

std::vector<std::string> SensorProfileNames() { return {"ideal", "structured-light", "stereo"}; }

SensorProfile NamedSensorProfile(const std::string& name) {
  SensorProfile p;
  p.name = name;
  if (name == "ideal") return p;
  if (name == "structured-light") {
    // A high-end industrial structured-light scanner (Photoneo PhoXi M class) at the cell's 1 m.
    p.depth_noise = 0.35 * kMm;
    p.dropout = 0.002;
    p.baseline = 0.30;
    p.max_incidence = 75 * kDeg;
    p.flying_pixels = 0.3;
    p.intensity_noise = 2.0;
    p.extrinsic_translation = 1.0 * kMm;
    p.extrinsic_rotation = 0.2 * kDeg;
    return p;
  }
  if (name == "stereo") {
    // An active-stereo RGB-D camera (Intel RealSense D415 class) at 1 m.
    p.depth_noise = 1.5 * kMm;
    p.dropout = 0.02;
    p.baseline = 0.055;
    p.max_incidence = 70 * kDeg;
    p.flying_pixels = 0.5;
    p.edge_spread = 3;
    p.intensity_noise = 4.0;
    p.extrinsic_translation = 2.0 * kMm;
    p.extrinsic_rotation = 0.4 * kDeg;
    return p;
  }
  std::string known;
  for (const auto& n : SensorProfileNames()) known += (known.empty() ? "" : ", ") + n;
  throw InputError(fmt::format("--sensor: unknown sensor '{}' (known: {}, or a FILE.json)", name, known));
}

SensorProfile LoadSensorProfile(const std::string& name_or_file) {
  const bool is_file = name_or_file.size() > 5 && name_or_file.compare(name_or_file.size() - 5, 5, ".json") == 0;
  if (!is_file) return NamedSensorProfile(name_or_file);
  const Json json = ReadJsonFile(name_or_file);
  SensorProfile p = SensorProfileFromJson(JsonField(json, name_or_file, ""));
  if (!json.contains("name")) p.name = std::filesystem::path(name_or_file).stem().string();
  return p;
}

Json ToJson(const SensorProfile& p) {
  return Json{{"name", p.name},
              {"depth_noise_mm", p.depth_noise / kMm},
              {"depth_noise_distance_m", p.depth_noise_distance},
              {"dropout", p.dropout},
              {"baseline_mm", p.baseline / kMm},
              {"max_incidence_deg", p.max_incidence / kDeg},
              {"edge_step_mm", p.edge_step / kMm},
              {"flying_pixels", p.flying_pixels},
              {"edge_spread_px", p.edge_spread},
              {"intensity_noise", p.intensity_noise},
              {"extrinsic_translation_mm", p.extrinsic_translation / kMm},
              {"extrinsic_rotation_deg", p.extrinsic_rotation / kDeg}};
}

SensorProfile SensorProfileFromJson(const JsonField& json) {
  json.ExpectObject();
  static const std::set<std::string> kKeys = {"name",           "base",          "depth_noise_mm", "depth_noise_distance_m",
                                              "dropout",        "baseline_mm",   "max_incidence_deg", "edge_step_mm",
                                              "flying_pixels",  "edge_spread_px", "intensity_noise", "extrinsic_translation_mm",
                                              "extrinsic_rotation_deg"};
  for (const auto& item : json.json().items())
    if (!kKeys.count(item.key())) json.At(item.key()).Fail("unknown field (see docs/SENSORS.md)");
  SensorProfile p = json.Has("base") ? NamedSensorProfile(json.At("base").String()) : SensorProfile{};
  if (json.Has("name")) p.name = json.At("name").String();
  auto number = [&](const char* key, double& field, double scale) {
    if (json.Has(key)) field = json.At(key).Number() * scale;
  };
  number("depth_noise_mm", p.depth_noise, kMm);
  number("depth_noise_distance_m", p.depth_noise_distance, 1);
  number("dropout", p.dropout, 1);
  number("baseline_mm", p.baseline, kMm);
  number("max_incidence_deg", p.max_incidence, kDeg);
  number("edge_step_mm", p.edge_step, kMm);
  number("flying_pixels", p.flying_pixels, 1);
  if (json.Has("edge_spread_px")) p.edge_spread = json.At("edge_spread_px").Integer();
  number("intensity_noise", p.intensity_noise, 1);
  number("extrinsic_translation_mm", p.extrinsic_translation, kMm);
  number("extrinsic_rotation_deg", p.extrinsic_rotation, kDeg);
  p.Validate(json.Where());
  return p;
}

void ApplySensorErrors(const SensorProfile& profile, RgbdFrame& frame, Rng& rng) {
  if (profile.IsIdeal()) return;
  F2F_CHECK(frame.depth.type() == CV_32FC1 && frame.intensity.type() == CV_8UC1, "ApplySensorErrors: a validated frame");
  cv::Mat depth = frame.depth;  // shares the frame's buffer, changed in place below
  // Scratch images kept per thread: fresh multi-megabyte buffers every frame cost more in page
  // faults than the whole error model.
  thread_local cv::Mat flags, partner, far, nearest;
  flags.create(depth.size(), CV_8UC1);
  flags.setTo(0);
  partner.create(depth.size(), CV_32FC1);
  if (profile.edge_spread > 0) {
    // Foreground fattening: the nearest depth within the matching window wins across a step.
    depth.copyTo(far);
    far.setTo(std::numeric_limits<float>::max(), depth <= 0);
    const int k = 2 * profile.edge_spread + 1;
    cv::erode(far, nearest, cv::getStructuringElement(cv::MORPH_RECT, {k, k}));
  }
  PixelNoise noise(rng);
  const float sigma_scale = float(profile.depth_noise / (profile.depth_noise_distance * profile.depth_noise_distance));
  const float flying = float(profile.flying_pixels), edge_step = float(profile.edge_step);
  const int rows = depth.rows, cols = depth.cols;
  // The flags come from the ideal depth, before any row changes. (One interleaved pass down the
  // image, each row still in cache for every step that reads it, measured 4% slower.)
  MarkShadows(depth, frame.camera.fx, profile.baseline, flags);
  MarkStepsAndIncidence(depth, frame.camera, profile.edge_step, profile.max_incidence, flags, partner);
  for (int v = 0; v < rows; ++v) {
    float* d = depth.ptr<float>(v);
    const uint8_t* f = flags.ptr<uint8_t>(v);
    const uint32_t row0 = uint32_t(v) * uint32_t(cols);
    if (profile.edge_spread > 0) {
      const float* n = nearest.ptr<float>(v);
      for (int u = 0; u < cols; ++u)
        if (d[u] > 0 && n[u] < d[u] - edge_step) d[u] = n[u];
    }
    if (flying > 0) {  // rare: only across depth steps, so a sparse pass before the vector one
      const float* p = partner.ptr<float>(v);
      ForEachFlagged(f, cols, kStep, [&](int u) {
        if (PixelNoise::Unit(noise.Bits(row0 + u, PixelNoise::kFlying)) < flying)
          d[u] += PixelNoise::Unit(noise.Bits(row0 + u, PixelNoise::kFlyingDepth)) * (p[u] - d[u]);
      });
    }
    NoiseDepthRow(d, f, cols, row0, noise, sigma_scale, float(profile.dropout));
  }
  if (profile.intensity_noise > 0) {
    const int icols = frame.intensity.cols;
    for (int v = 0; v < frame.intensity.rows; ++v)
      NoiseIntensityRow(frame.intensity.ptr<uint8_t>(v), icols, uint32_t(v) * uint32_t(icols), noise, float(profile.intensity_noise));
  }
}

geometry::RigidTransform DrawExtrinsicError(const SensorProfile& profile, const Eigen::Vector3d& pivot_W, Rng& rng) {
  geometry::RigidTransform X = geometry::RigidTransform::Identity();
  if (profile.extrinsic_translation == 0 && profile.extrinsic_rotation == 0) return X;
  // Per-axis standard deviations so that the root-mean-square magnitude is the stated one.
  const double st = profile.extrinsic_translation / std::sqrt(3.0), sr = profile.extrinsic_rotation / std::sqrt(3.0);
  const Eigen::Vector3d t(Gaussian(rng, st), Gaussian(rng, st), Gaussian(rng, st));
  const Eigen::Vector3d w(Gaussian(rng, sr), Gaussian(rng, sr), Gaussian(rng, sr));
  const Eigen::Matrix3d R = w.norm() > 0 ? Eigen::AngleAxisd(w.norm(), w.normalized()).toRotationMatrix() : Eigen::Matrix3d::Identity();
  X.linear() = R;
  X.translation() = pivot_W - R * pivot_W + t;
  return X;
}

}  // namespace form2fit::perception
