#include "form2fit/nn/training_data.h"

#include <algorithm>
#include <cmath>
#include <map>

#include <fmt/format.h>
#include <opencv2/imgproc.hpp>

#include "form2fit/common/error.h"
#include "form2fit/common/progress.h"
#include "form2fit/nn/inputs.h"
#include "form2fit/perception/heightmap.h"
#include "form2fit/perception/heightmap_shadows.h"
#include "form2fit/perception/sensor_profile.h"

namespace form2fit::nn {

namespace fs = std::filesystem;

namespace {

cv::Mat Union(const cv::Mat& a, const cv::Mat& b) {
  if (a.empty()) return b.clone();
  cv::Mat out;
  cv::bitwise_or(a, b, out);
  return out;
}

/// The network-resolution affine (OpenCV pixel coordinates: x = col, y = row, centres at
/// integers) of AugmentKitPoint, from three points so that the two can never disagree.
cv::Mat NetworkAffine(const geometry::Workspace& ws, int downsample, double angle, const Eigen::Vector2d& shift_rc) {
  cv::Point2f src[3] = {{0, 0}, {1, 0}, {0, 1}}, dst[3];
  for (int i = 0; i < 3; ++i) {
    const Eigen::Vector2d rc_net(src[i].y + 0.5, src[i].x + 0.5);
    const Eigen::Vector2d moved = ToNetworkRc(data::AugmentKitPoint(FromNetworkRc(rc_net, downsample), ws, angle, shift_rc), downsample);
    dst[i] = cv::Point2f(static_cast<float>(moved.y() - 0.5), static_cast<float>(moved.x() - 0.5));
  }
  return cv::getAffineTransform(src, dst);
}

cv::Mat Warp(const cv::Mat& image, const cv::Mat& affine, int interpolation) {
  if (image.empty()) return image;
  cv::Mat out;
  cv::warpAffine(image, out, affine, image.size(), interpolation, cv::BORDER_CONSTANT, cv::Scalar::all(0));
  return out;
}

bool InsideHalf(const Eigen::Vector2d& rc, const geometry::Workspace& ws) {
  return rc.x() >= 0 && rc.x() < ws.rows() && rc.y() >= 0 && rc.y() < ws.half_cols();
}

/// The second viewpoint of the sensor a dataset's manifest records with its camera (X_WC and
/// "sensor"), or none: no sensor recorded (an ideal camera) or no baseline.
std::optional<Eigen::Vector3d> ManifestViewpoint(const Json& manifest, const fs::path& dir) {
  if (!manifest.contains("camera") || !manifest["camera"].is_object()) return std::nullopt;
  const std::string context = (dir / "manifest.json").string();
  const JsonField camera(manifest["camera"], context, "camera");
  if (!camera.Has("sensor") || !camera.Has("X_WC")) return std::nullopt;
  const perception::SensorProfile sensor = perception::SensorProfileFromJson(camera.At("sensor"));
  if (sensor.baseline == 0) return std::nullopt;
  return perception::SecondViewpoint(geometry::RigidTransformFromJson(camera.At("X_WC")), sensor.baseline);
}

}  // namespace

TrainingSet LoadTrainingSet(const std::vector<fs::path>& dirs, int downsample, int max_correspondences, bool progress, bool fine_matching) {
  if (dirs.empty()) throw InputError("--data: no dataset given");
  TrainingSet set;
  set.downsample = downsample;
  for (size_t source = 0; source < dirs.size(); ++source) {
    const data::DatasetReader reader(dirs[source]);
    const geometry::Workspace ws = reader.workspace();
    if (source == 0) {
      set.workspace = ws.config();
    } else if (!geometry::SameGrid(ws.config(), set.workspace)) {
      throw InputError(fmt::format("{}/manifest.json: workspace: {} differs from {}'s", dirs[source].string(),
                                   geometry::DescribeGrid(ws.config()), dirs[0].string()));
    }
    set.sources.push_back(dirs[source].string());
    set.kits.push_back(reader.manifest().value("kit", std::string()));
    const std::optional<Eigen::Vector3d> viewpoint = ManifestViewpoint(reader.manifest(), dirs[source]);
    const int half = ws.half_cols();

    std::map<int, std::vector<int>> by_sequence;
    for (const auto& [seq, step] : reader.Steps()) by_sequence[seq].push_back(step);
    size_t total = 0;
    for (const auto& [seq, steps] : by_sequence) total += steps.size();
    Progress bar(fmt::format("reading {}", dirs[source].filename().string()), static_cast<int>(std::max<size_t>(total, 1)), progress);
    int done = 0;
    for (auto& [seq, steps] : by_sequence) {
      std::sort(steps.begin(), steps.end());
      std::vector<data::StepSample> samples;
      for (int step : steps) {
        samples.push_back(reader.ReadStep(seq, step));
        bar.Update(++done);
      }
      // Only the consecutive steps from 0 describe one disassembly.
      size_t n = 0;
      while (n < samples.size() && samples[n].step == static_cast<int>(n)) ++n;
      samples.resize(n);
      if (n == 0) continue;
      const data::Split split = samples[0].split;

      // Later holes (objects still in the kit before step k) and earlier objects (already out).
      std::vector<cv::Mat> holes_from(n + 1), objects_upto(n);
      for (size_t k = n; k-- > 0;) holes_from[k] = Union(holes_from[k + 1], samples[k].labels.hole_mask);
      for (size_t k = 0; k < n; ++k) objects_upto[k] = Union(k ? objects_upto[k - 1] : cv::Mat(), samples[k].labels.object_mask);
      cv::Mat emptied;

      for (size_t k = 0; k < n; ++k) {
        const data::StepSample& s = samples[k];
        const data::DisassemblyStep& st = s.record.step;
        auto base = [&, sequence = seq](bool kit_half) {  // a copy: C++17 lambdas cannot capture a structured binding
          MapSample m;
          m.source = static_cast<int>(source);
          m.sequence = sequence;
          m.step = static_cast<int>(k);
          m.split = split;
          m.kit_half = kit_half;
          m.viewpoint_W = viewpoint;
          return m;
        };
        if (k == 0) {  // the full kit: nowhere to place
          MapSample full = base(true);
          full.input = NetworkInput(perception::KitHalf(st.before, ws), downsample);
          full.valid = cv::Mat::zeros(full.input.size(), CV_8UC1);
          full.strict = full.valid.clone();
          set.place.push_back(std::move(full));
        }
        MapSample kit = base(true);
        kit.input = NetworkInput(perception::KitHalf(st.before, ws), downsample);
        for (size_t j = k; j < n; ++j) kit.positives.push_back(samples[j].record.step.p_rc);
        kit.negatives = st.failed_rc;
        kit.valid = DownsampleMask(holes_from[k], downsample);
        set.suction.push_back(std::move(kit));

        MapSample obj = base(false);
        obj.input = NetworkInput(perception::ObjectHalf(st.after, ws), downsample);
        for (size_t j = 0; j <= k; ++j) obj.positives.push_back(samples[j].record.step.q_rc - Eigen::Vector2d(0, half));
        obj.valid = DownsampleMask(objects_upto[k], downsample);
        set.suction.push_back(std::move(obj));

        const cv::Mat emptied_before = emptied.empty() ? cv::Mat::zeros(s.labels.hole_mask.size(), CV_8UC1) : emptied.clone();
        emptied = Union(emptied, s.labels.hole_mask);
        MapSample place = base(true);
        const cv::Mat kit_after = NetworkInput(perception::KitHalf(st.after, ws), downsample);
        place.input = kit_after;
        place.positives.push_back(st.p_rc);
        place.valid = DownsampleMask(emptied, downsample);
        place.strict = DownsampleMask(s.labels.hole_mask, downsample);
        set.place.push_back(std::move(place));

        MatchSample match;
        match.source = static_cast<int>(source);
        match.sequence = seq;
        match.step = static_cast<int>(k);
        match.split = split;
        match.viewpoint_W = viewpoint;
        match.kit = kit_after;
        match.object = NetworkInput(perception::ObjectHalf(st.after, ws), downsample);
        if (fine_matching) {
          match.kit_fine = NetworkInput(perception::KitHalf(st.after, ws), 1);
          match.object_fine = NetworkInput(perception::ObjectHalf(st.after, ws), 1);
        }
        match.theta = s.labels.theta;
        match.other_holes = DownsampleMask(emptied_before, downsample);
        const auto& corr = s.labels.correspondences;
        const size_t stride = std::max<size_t>(1, (corr.size() + max_correspondences - 1) / std::max(1, max_correspondences));
        for (size_t i = 0; i < corr.size(); i += stride)
          match.correspondences.emplace_back(corr[i].hole_rc.cast<double>() + Eigen::Vector2d(0.5, 0.5), corr[i].object_rc);
        if (!match.correspondences.empty()) set.matching.push_back(std::move(match));
      }
    }
    bar.Finish();
  }
  if (set.suction.empty()) throw InputError(fmt::format("--data: {}: no complete steps", dirs[0].string()));
  return set;
}

Normalisation ComputeNormalisation(const TrainingSet& set) {
  double n = 0, sg = 0, sg2 = 0, sh = 0, sh2 = 0;
  for (const MapSample& m : set.suction) {
    if (m.split != data::Split::kTrain) continue;
    for (int r = 0; r < m.input.rows; ++r) {
      const cv::Vec2f* row = m.input.ptr<cv::Vec2f>(r);
      for (int c = 0; c < m.input.cols; ++c) {
        sg += row[c][0];
        sg2 += double(row[c][0]) * row[c][0];
        sh += row[c][1];
        sh2 += double(row[c][1]) * row[c][1];
      }
    }
    n += m.input.total();
  }
  Normalisation norm;
  if (n == 0) return norm;
  norm.gray_mean = sg / n;
  norm.height_mean = sh / n;
  norm.gray_std = std::max(1e-3, std::sqrt(std::max(0.0, sg2 / n - norm.gray_mean * norm.gray_mean)));
  norm.height_std = std::max(1e-4, std::sqrt(std::max(0.0, sh2 / n - norm.height_mean * norm.height_mean)));
  return norm;
}

void RecastShadows(cv::Mat& input, const geometry::Workspace& ws, int downsample, const Eigen::Vector3d& viewpoint_W) {
  if (input.type() != CV_32FC2) throw InputError("recast shadows: the network input must be CV_32FC2 (gray, height)");
  if (input.empty()) return;
  cv::Mat height;
  cv::extractChannel(input, height, 1);
  // Network pixel (i, j) covers heightmap cells [i k, (i + 1) k) x [j k, (j + 1) k).
  const double centre = (downsample - 1) / 2.0;
  const Eigen::Vector2d first_cell_W = ws.CellCenter(centre, centre);
  const double pixel = downsample * ws.pixel_size();
  const cv::Mat shadow = perception::HeightmapShadows(height, first_cell_W, pixel, viewpoint_W);
  const perception::HeightmapOptions heightmap;
  const int radius = std::max(1, static_cast<int>(std::lround(double(heightmap.fill_radius) / downsample)));
  cv::Mat lit;
  cv::bitwise_not(shadow, lit);
  // The heightmap's lowest fill (ComputeHeightmap): the lowest unshadowed pixel within the
  // window, or the shadow's far end when that is lower. Fills are read from unshadowed pixels
  // only and written to shadowed ones, so no fill feeds another.
  const perception::ShadowEnds ends(height, lit, first_cell_W, pixel, viewpoint_W, heightmap.shadow_reach);
  for (int r = 0; r < input.rows; ++r) {
    const uchar* dark = shadow.ptr<uchar>(r);
    cv::Vec2f* out = input.ptr<cv::Vec2f>(r);
    for (int c = 0; c < input.cols; ++c) {
      if (!dark[c]) continue;
      cv::Vec2f fill(0, 0);
      bool found = false;
      for (int rr = std::max(0, r - radius); rr <= std::min(input.rows - 1, r + radius); ++rr)
        for (int cc = std::max(0, c - radius); cc <= std::min(input.cols - 1, c + radius); ++cc) {
          if (shadow.at<uchar>(rr, cc)) continue;
          const cv::Vec2f v = input.at<cv::Vec2f>(rr, cc);
          if (!found || v[1] < fill[1]) fill = v, found = true;
        }
      if (const auto end = ends.At(r, c)) {  // none with a reach of 0
        const cv::Vec2f v = input.at<cv::Vec2f>(end->y, end->x);
        if (!found || v[1] < fill[1]) fill = v, found = true;
      }
      out[c] = fill;
    }
  }
}

MapSample AugmentMapSample(const MapSample& s, const geometry::Workspace& ws, int downsample, double angle, const Eigen::Vector2d& shift_rc,
                           bool recast_shadows) {
  if (!s.kit_half) return s;
  MapSample out = s;
  const cv::Mat affine = NetworkAffine(ws, downsample, angle, shift_rc);
  out.input = Warp(s.input, affine, cv::INTER_LINEAR);
  if (recast_shadows && s.viewpoint_W) RecastShadows(out.input, ws, downsample, *s.viewpoint_W);
  out.valid = Warp(s.valid, affine, cv::INTER_NEAREST);
  out.strict = Warp(s.strict, affine, cv::INTER_NEAREST);
  for (auto [from, to] : {std::pair{&s.positives, &out.positives}, std::pair{&s.negatives, &out.negatives}}) {
    to->clear();
    for (const auto& rc : *from) {
      const Eigen::Vector2d moved = data::AugmentKitPoint(rc, ws, angle, shift_rc);
      if (InsideHalf(moved, ws)) to->push_back(moved);
    }
  }
  return out;
}

MatchSample AugmentMatchSample(const MatchSample& s, const geometry::Workspace& ws, int downsample, double angle,
                               const Eigen::Vector2d& shift_rc, bool recast_shadows) {
  MatchSample out = s;
  const cv::Mat affine = NetworkAffine(ws, downsample, angle, shift_rc);
  out.kit = Warp(s.kit, affine, cv::INTER_LINEAR);
  if (!s.kit_fine.empty()) out.kit_fine = Warp(s.kit_fine, NetworkAffine(ws, 1, angle, shift_rc), cv::INTER_LINEAR);
  if (recast_shadows && s.viewpoint_W) {
    RecastShadows(out.kit, ws, downsample, *s.viewpoint_W);
    if (!out.kit_fine.empty()) RecastShadows(out.kit_fine, ws, 1, *s.viewpoint_W);
  }
  out.other_holes = Warp(s.other_holes, affine, cv::INTER_NEAREST);
  out.theta = s.theta - angle;
  out.correspondences.clear();
  for (const auto& [kit_rc, object_rc] : s.correspondences) {
    const Eigen::Vector2d moved = data::AugmentKitPoint(kit_rc, ws, angle, shift_rc);
    if (InsideHalf(moved, ws)) out.correspondences.emplace_back(moved, object_rc);
  }
  return out;
}

MatchSample CropObjectWindow(const MatchSample& s, int rows, int cols, int downsample) {
  rows = std::min(rows, s.object.rows), cols = std::min(cols, s.object.cols);
  if (rows == s.object.rows && cols == s.object.cols) return s;
  // Without correspondences, about the half's middle: a step's images share one size.
  Eigen::Vector2d mean(s.object.rows / 2.0, s.object.cols / 2.0);
  if (!s.correspondences.empty()) {
    mean.setZero();
    for (const auto& c : s.correspondences) mean += ToNetworkRc(c.second, downsample);
    mean /= static_cast<double>(s.correspondences.size());
  }
  const int r0 = std::clamp(static_cast<int>(std::lround(mean.x() - rows / 2.0)), 0, s.object.rows - rows);
  const int c0 = std::clamp(static_cast<int>(std::lround(mean.y() - cols / 2.0)), 0, s.object.cols - cols);
  MatchSample out = s;
  out.object = s.object(cv::Rect(c0, r0, cols, rows)).clone();
  if (!s.object_fine.empty())
    out.object_fine = s.object_fine(cv::Rect(c0 * downsample, r0 * downsample, cols * downsample, rows * downsample)).clone();
  const Eigen::Vector2d moved(r0 * downsample, c0 * downsample);  // heightmap cells
  for (auto& c : out.correspondences) c.second -= moved;
  return out;
}

namespace {

template <typename Sample, typename Augment, typename Keeps>
Sample RandomAugmentImpl(const Sample& s, const geometry::Workspace& ws, const TrainOptions& o, Rng& rng, Augment augment, Keeps keeps) {
  const double max_angle = o.augment_max_angle_deg * M_PI / 180;
  const double max_shift = o.augment_max_shift_mm / 1000 / ws.pixel_size();
  for (int attempt = 0; attempt < 20; ++attempt) {
    const double angle = Uniform(rng, -max_angle, max_angle);
    const Eigen::Vector2d shift(Uniform(rng, -max_shift, max_shift), Uniform(rng, -max_shift, max_shift));
    Sample out = augment(s, angle, shift);
    if (keeps(s, out)) return out;
  }
  return s;
}

}  // namespace

MapSample RandomAugment(const MapSample& s, const geometry::Workspace& ws, int downsample, const TrainOptions& o, Rng& rng) {
  if (!s.kit_half) return s;
  return RandomAugmentImpl(
      s, ws, o, rng,
      [&](const MapSample& x, double a, const Eigen::Vector2d& t) { return AugmentMapSample(x, ws, downsample, a, t, o.recast_shadows); },
      [](const MapSample& a, const MapSample& b) { return a.positives.size() == b.positives.size(); });
}

MatchSample RandomAugment(const MatchSample& s, const geometry::Workspace& ws, int downsample, const TrainOptions& o, Rng& rng) {
  return RandomAugmentImpl(
      s, ws, o, rng,
      [&](const MatchSample& x, double a, const Eigen::Vector2d& t) {
        return AugmentMatchSample(x, ws, downsample, a, t, o.recast_shadows);
      },
      [](const MatchSample& a, const MatchSample& b) { return a.correspondences.size() == b.correspondences.size(); });
}

}  // namespace form2fit::nn
