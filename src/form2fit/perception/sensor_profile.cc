#include "form2fit/perception/sensor_profile.h"

#include <array>
#include <filesystem>
#include <cmath>
#include <limits>
#include <set>

#include <fmt/format.h>
#include <opencv2/imgproc.hpp>

#include "form2fit/common/error.h"
#include "form2fit/perception/pinhole_camera.h"

namespace form2fit::perception {
namespace {

constexpr double kMm = 1e-3;
constexpr double kDeg = M_PI / 180;
/// A pixel is in shadow when a pixel nearer the projector maps past it by more than this
/// (projector pixels): keeps rounding from shadowing a plane seen edge-on.
constexpr double kShadowTolerance = 1e-3;

/// Per-pixel flags of the error model, computed on the ideal depth before any change.
constexpr uint8_t kShadow = 1, kOblique = 2, kStep = 4;

/// Per-pixel randomness fast enough for a 616k-pixel frame in a few milliseconds, counter-based:
/// a pixel's bits are a hash of (frame seed, stream, pixel index), so the loops carry no
/// generator state from pixel to pixel (no chain to wait on, any order gives the same frame).
/// Standard normals are the sum of two entries of a table of 4096 normals over sqrt 2 drawn from
/// the caller's generator (the sum of two independent such normals is standard).
class PixelNoise {
 public:
  explicit PixelNoise(Rng& rng) : seed_(rng()) {
    std::normal_distribution<float> normal;
    for (float& v : table_) v = normal(rng) * float(M_SQRT1_2);
  }
  /// 64 well-mixed bits for pixel `index` of stream `stream` (the SplitMix64 finaliser).
  uint64_t Bits(uint64_t index, uint64_t stream) const {
    uint64_t z = seed_ + (index * 4 + stream + 1) * 0x9E3779B97F4A7C15ULL;
    z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ULL;
    z = (z ^ (z >> 27)) * 0x94D049BB133111EBULL;
    return z ^ (z >> 31);
  }
  /// A standard normal from the low 24 bits of `bits`.
  float Normal(uint64_t bits) const { return table_[bits & 4095] + table_[(bits >> 12) & 4095]; }
  /// A uniform number in [0, 1) from the high 24 bits of `bits`.
  static float Unit(uint64_t bits) { return float(bits >> 40) * (1.0f / 16777216.0f); }

 private:
  uint64_t seed_;
  std::array<float, 4096> table_;
};

/// The streams of PixelNoise::Bits.
constexpr uint64_t kDepthStream = 0, kFlyingStream = 1, kIntensityStream = 2;

/// Marks kShadow where the other viewpoint (baseline along +x_C) cannot see, for a rectified
/// pair: the viewpoint's column of pixel u is x = u - fx b / z; a surface nearer to it (smaller z)
/// maps further towards -x for b > 0, so u is hidden when some pixel on its far side maps past it.
void MarkShadows(const cv::Mat& depth, double fx, double baseline, cv::Mat& flags) {
  if (baseline == 0) return;
  // Single precision: x spans a few hundred pixels, so its rounding (1e-4 px) is far below the
  // tolerance.
  const float fb = float(fx * baseline), tolerance = float(kShadowTolerance);
  const int cols = depth.cols;
  for (int v = 0; v < depth.rows; ++v) {
    const float* d = depth.ptr<float>(v);
    uint8_t* s = flags.ptr<uint8_t>(v);
    if (baseline > 0) {
      float lowest = std::numeric_limits<float>::infinity();
      for (int u = cols - 1; u >= 0; --u) {
        if (d[u] <= 0) continue;
        const float x = float(u) - fb / d[u];
        if (x > lowest + tolerance) s[u] |= kShadow;
        lowest = std::min(lowest, x);
      }
    } else {
      float highest = -std::numeric_limits<float>::infinity();
      for (int u = 0; u < cols; ++u) {
        if (d[u] <= 0) continue;
        const float x = float(u) - fb / d[u];
        if (x < highest - tolerance) s[u] |= kShadow;
        highest = std::max(highest, x);
      }
    }
  }
}

/// Depth steps: kStep where a 4-neighbour is more than `step` away, with that (furthest)
/// neighbour's depth in `partner` (read only there); kOblique where the surface is seen too
/// obliquely (normal over the four neighbours, only where none of them is across a step).
void MarkStepsAndIncidence(const cv::Mat& depth, const PinholeCamera& cam, double step, double max_incidence, cv::Mat& flags,
                           cv::Mat& partner) {
  const int incidence = max_incidence < M_PI / 2;
  const float min_cos2 = float(std::cos(max_incidence) * std::cos(max_incidence));
  const float ifx = float(1 / cam.fx), ify = float(1 / cam.fy), cx = float(cam.cx), cy = float(cam.cy);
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
      // Central differences of the back-projected points; the normal is their cross product.
      const float xl = (u - 1 - cx) * ifx * l, xr = (u + 1 - cx) * ifx * r;
      const float yl = (v - cy) * ify * l, yr = (v - cy) * ify * r;
      const float xu = (u - cx) * ifx * a, xd = (u - cx) * ifx * b;
      const float yu = (v - 1 - cy) * ify * a, yd = (v + 1 - cy) * ify * b;
      const float ax = xr - xl, ay = yr - yl, az = r - l;
      const float bx = xd - xu, by = yd - yu, bz = b - a;
      const float nx = ay * bz - az * by, ny = az * bx - ax * bz, nz = ax * by - ay * bx;
      const float rx = (u - cx) * ifx, ry = (v - cy) * ify;  // viewing ray (z = 1)
      const float dot = nx * rx + ny * ry + nz;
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
  MarkShadows(depth, frame.camera.fx, profile.baseline, flags);
  MarkStepsAndIncidence(depth, frame.camera, profile.edge_step, profile.max_incidence, flags, partner);
  if (profile.edge_spread > 0) {
    // Foreground fattening: the nearest depth within the matching window wins across a step.
    depth.copyTo(far);
    far.setTo(std::numeric_limits<float>::max(), depth <= 0);
    const int k = 2 * profile.edge_spread + 1;
    cv::erode(far, nearest, cv::getStructuringElement(cv::MORPH_RECT, {k, k}));
    for (int v = 0; v < depth.rows; ++v) {
      float* d = depth.ptr<float>(v);
      const float* n = nearest.ptr<float>(v);
      for (int u = 0; u < depth.cols; ++u)
        if (d[u] > 0 && n[u] < d[u] - float(profile.edge_step)) d[u] = n[u];
    }
  }
  PixelNoise noise(rng);
  const float sigma_scale = float(profile.depth_noise / (profile.depth_noise_distance * profile.depth_noise_distance));
  const float dropout = float(profile.dropout), flying = float(profile.flying_pixels);
  const int cols = depth.cols;
  for (int v = 0; v < depth.rows; ++v) {
    float* d = depth.ptr<float>(v);
    const uint8_t* f = flags.ptr<uint8_t>(v);
    const float* p = partner.ptr<float>(v);
    const uint64_t row0 = static_cast<uint64_t>(v) * cols;
    for (int u = 0; u < cols; ++u) {
      const float z0 = d[u];
      const uint64_t bits = noise.Bits(row0 + u, kDepthStream);
      float z = z0;
      if ((f[u] & kStep) && flying > 0) {  // rare: only across depth steps
        const uint64_t more = noise.Bits(row0 + u, kFlyingStream);
        if (PixelNoise::Unit(more) < flying) z += PixelNoise::Unit(more << 24) * (p[u] - z);
      }
      const bool lost = (f[u] & (kShadow | kOblique)) || PixelNoise::Unit(bits) < dropout;
      const float noisy = std::max(0.0f, z + sigma_scale * z * z * noise.Normal(bits));
      d[u] = z0 <= 0 ? z0 : lost ? 0.0f : noisy;
    }
  }
  if (profile.intensity_noise > 0) {
    const float sigma = float(profile.intensity_noise);
    const int icols = frame.intensity.cols;
    for (int v = 0; v < frame.intensity.rows; ++v) {
      uint8_t* i = frame.intensity.ptr<uint8_t>(v);
      const uint64_t row0 = static_cast<uint64_t>(v) * icols;
      for (int u = 0; u < icols; ++u)
        i[u] = uint8_t(std::clamp(float(i[u]) + sigma * noise.Normal(noise.Bits(row0 + u, kIntensityStream)) + 0.5f, 0.0f, 255.0f));
    }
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
