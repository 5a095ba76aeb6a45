#include "form2fit/planning/pose_estimate.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <map>

#include <fmt/format.h>
#include <opencv2/imgproc.hpp>

#include "form2fit/common/error.h"
#include "form2fit/common/statistics.h"
#include "form2fit/common/random.h"
#include "form2fit/nn/inputs.h"
#include "form2fit/planning/planner.h"

namespace form2fit::planning {
namespace {

// Heights of the cells of `mask` (a half's grid, columns from col0 of the full grid).
std::vector<double> HeightsUnder(const cv::Mat& mask, const perception::Heightmap& full, int col0) {
  std::vector<double> h;
  for (int r = 0; r < mask.rows; ++r)
    for (int c = 0; c < mask.cols; ++c)
      if (mask.at<uint8_t>(r, c)) h.push_back(full.height.at<float>(r, c + col0));
  return h;
}

std::vector<Candidate> PixelsOf(const cv::Mat& net_mask, int stride) {
  std::vector<Candidate> out;
  for (int r = 0; r < net_mask.rows; r += stride)
    for (int c = 0; c < net_mask.cols; c += stride)
      if (net_mask.at<uint8_t>(r, c)) out.push_back({Eigen::Vector2i(r, c), 1.0f});
  return out;
}

void CheckMask(const cv::Mat& mask, int rows, int cols, const char* what) {
  if (mask.type() != CV_8UC1 || mask.rows != rows || mask.cols != cols)
    throw InputError(fmt::format("pose estimate: {}: must be {}x{} (cols x rows) 8-bit, got {}x{} type {}", what, cols, rows, mask.cols,
                                 mask.rows, mask.type()));
}

// The fit turned to the consensus bin plus the sub-bin offset (PoseEstimateOptions::sub_bin_turn)
// and refitted at that angle on its inliers; `inliers` stays RANSAC's count.
void TurnBetweenBins(PoseEstimate& e, const std::vector<Eigen::Vector2d>& src, const std::vector<Eigen::Vector2d>& dst, double inlier_threshold) {
  const int R = static_cast<int>(e.rotation_cost.size()), k = e.rotation;
  std::vector<Eigen::Vector2d> s, d;
  for (int i : geometry::InliersOf(e.fit, src, dst, inlier_threshold)) s.push_back(src[i]), d.push_back(dst[i]);
  if (s.empty()) return;
  e.rotation_offset = SubBinTurn(e.rotation_cost, e.rotation_votes, k);
  // Object -> kit turns by minus the kit stream's rotation.
  const int inliers = e.fit.inliers;
  e.fit = geometry::FitRigid2AtAngle(s, d, geometry::WrapAngle(-nn::RotationAngle(k, R) - e.rotation_offset * 2 * M_PI / R));
  e.fit.inliers = inliers;
}

}  // namespace

double SubBinTurn(const std::vector<double>& cost, const std::vector<int>& votes, int k) {
  const int R = static_cast<int>(cost.size());
  if (R < 3 || static_cast<int>(votes.size()) != R || k < 0 || k >= R) return 0;
  const int before = (k + R - 1) % R, after = (k + 1) % R;
  const double by_distance = SubBinOffset(cost[before], cost[k], cost[after]);
  const double by_votes = SubBinOffset(-votes[before], -votes[k], -votes[after]);
  return 0.5 * (by_distance + by_votes);
}

geometry::RigidTransform LiftToSpace(const geometry::RigidFit2& fit, double dz) {
  geometry::RigidTransform T = geometry::RigidTransform::Identity();
  T.linear() = Eigen::AngleAxisd(fit.angle, Eigen::Vector3d::UnitZ()).toRotationMatrix();
  T.translation() = Eigen::Vector3d(fit.t.x(), fit.t.y(), dz);
  return T;
}

PoseEstimate EstimatePose(const nn::DescriptorMap& object, const nn::KitDescriptorSet& kit, const cv::Mat& object_mask,
                          const cv::Mat& hole_mask, const perception::Heightmap& full, const geometry::Workspace& ws,
                          int downsample, const PoseEstimateOptions& options) {
  const int half = ws.half_cols();
  if (full.rows() != ws.rows() || full.cols() != ws.cols())
    throw InputError(fmt::format("pose estimate: heightmap {}x{} (cols x rows) does not match the workspace {}x{}", full.cols(), full.rows(),
                                 ws.cols(), ws.rows()));
  CheckMask(object_mask, ws.rows(), ws.cols() - half, "object mask");
  CheckMask(hole_mask, ws.rows(), half, "hole mask");
  if (options.stride < 1) throw InputError(fmt::format("pose estimate: stride: must be >= 1, got {}", options.stride));
  PoseEstimate out;
  const std::vector<Candidate> obj_px = PixelsOf(nn::DownsampleMask(object_mask, downsample), options.stride);
  const std::vector<Candidate> hole_px = PixelsOf(nn::DownsampleMask(hole_mask, downsample), 1);
  if (obj_px.empty() || hole_px.empty() || kit.rotations.empty()) return out;

  // All object x hole pixel distances at every rotation, as the planner computes them. Each
  // object pixel's nearest hole pixel in rotation k's image gives the rotation's mean distance
  // and votes for the translation between the object image and that image; at the right rotation
  // the matches agree on one translation (the object is the turned hole, shifted), at wrong ones
  // they scatter, unless the object is compact enough that any turn's matches agree.
  const MatchResult m = MatchCandidates(object, kit, obj_px, hole_px, 0);
  const int R = static_cast<int>(kit.rotations.size());
  out.rotation_cost.assign(R, std::numeric_limits<double>::infinity());
  out.rotation_votes.assign(R, 0);
  std::vector<std::vector<Eigen::Index>> nearest(R);
  for (int k = 0; k < R; ++k) {
    const Eigen::MatrixXf& d = m.distances[k];
    const nn::DescriptorMap& kit_k = kit.rotations[k];
    const double angle = nn::RotationAngle(k, R);
    double sum = 0;
    int count = 0;
    nearest[k].assign(obj_px.size(), -1);
    std::map<std::pair<int, int>, int> votes;
    for (Eigen::Index i = 0; i < d.rows(); ++i) {
      Eigen::Index j;
      const float v = d.row(i).minCoeff(&j);
      if (!std::isfinite(v)) continue;
      sum += v;
      ++count;
      nearest[k][static_cast<size_t>(i)] = j;
      const Eigen::Vector2d u = nn::RotatePoint(kit.window.ToWindow(hole_px[static_cast<size_t>(j)].pixel.cast<double>() + Eigen::Vector2d(0.5, 0.5)),
                                                angle, kit_k.rows, kit_k.cols);
      const Eigen::Vector2d shift = u - (obj_px[static_cast<size_t>(i)].pixel.cast<double>() + Eigen::Vector2d(0.5, 0.5));
      ++votes[{static_cast<int>(std::lround(shift.x())), static_cast<int>(std::lround(shift.y()))}];
    }
    if (count == 0) continue;
    out.rotation_cost[k] = sum / count;
    int best_votes = 0;
    for (const auto& [key, n] : votes) {
      int around = 0;
      for (int dr = -1; dr <= 1; ++dr)
        for (int dc = -1; dc <= 1; ++dc) {
          const auto it = votes.find({key.first + dr, key.second + dc});
          if (it != votes.end()) around += it->second;
        }
      best_votes = std::max(best_votes, around);
    }
    out.rotation_votes[k] = best_votes;
  }
  // More votes, ties the lower mean distance; and the other way round.
  auto more_votes = [&](int a, int b) {
    return out.rotation_votes[a] > out.rotation_votes[b] ||
           (out.rotation_votes[a] == out.rotation_votes[b] && out.rotation_cost[a] < out.rotation_cost[b]);
  };
  auto nearer = [&](int a, int b) {
    return out.rotation_cost[a] < out.rotation_cost[b] ||
           (out.rotation_cost[a] == out.rotation_cost[b] && out.rotation_votes[a] > out.rotation_votes[b]);
  };
  std::vector<int> scored;  // rotations with a match (a finite mean distance)
  for (int k = 0; k < R; ++k)
    if (std::isfinite(out.rotation_cost[k])) scored.push_back(k);
  if (scored.empty()) return out;
  if (options.consensus == RotationConsensus::kTranslationVotes) {
    out.rotation = *std::min_element(scored.begin(), scored.end(), more_votes);
  } else {
    const int way = *std::min_element(scored.begin(), scored.end(), nearer);
    out.rotation = way;
    for (int step : {-1, 1}) {
      const int k = (way + step + R) % R;
      if (std::isfinite(out.rotation_cost[k]) && more_votes(k, out.rotation)) out.rotation = k;
    }
  }
  const std::vector<Eigen::Index>& best_hole = nearest[out.rotation];

  // Matches in W (metres): network pixel centres -> heightmap cells -> the workspace plane.
  auto to_w = [&](const Eigen::Vector2i& px, int col0) {
    const Eigen::Vector2d rc = nn::FromNetworkRc(px.cast<double>() + Eigen::Vector2d(0.5, 0.5), downsample);
    return ws.CellCenter(rc.x() - 0.5, rc.y() - 0.5 + col0);
  };
  std::vector<Eigen::Vector2d> src, dst;
  for (size_t i = 0; i < obj_px.size(); ++i) {
    if (best_hole[i] < 0) continue;
    src.push_back(to_w(obj_px[i].pixel, half));
    dst.push_back(to_w(hole_px[static_cast<size_t>(best_hole[i])].pixel, 0));
  }
  out.matches = static_cast<int>(src.size());
  out.fit = geometry::FitRigid2Ransac(src, dst, options.ransac);
  if (!out.fit.valid) return out;
  if (options.sub_bin_turn) TurnBetweenBins(out, src, dst, options.ransac.inlier_threshold);

  // Rise: the hole's floor (the emptied cavity, seen in this heightmap) minus what the object
  // rests on outside (a ring of cells around its mask).
  cv::Mat grown, ring;
  cv::dilate(object_mask, grown, cv::getStructuringElement(cv::MORPH_RECT, cv::Size(7, 7)));
  cv::dilate(object_mask, ring, cv::getStructuringElement(cv::MORPH_RECT, cv::Size(3, 3)));
  ring = grown & ~ring;
  const std::vector<double> floor = HeightsUnder(hole_mask, full, 0), around = HeightsUnder(ring, full, half);
  out.dz = (floor.empty() ? 0.0 : Median(floor)) - (around.empty() ? 0.0 : Median(around));
  out.change = LiftToSpace(out.fit, out.dz);
  out.valid = true;
  return out;
}

PoseEstimate EstimatePose(const nn::Model& model, const perception::Heightmap& full, const cv::Mat& object_mask,
                          const cv::Mat& hole_mask, const geometry::Workspace& ws, const PoseEstimateOptions& options) {
  if (!model.Has("matching")) throw InputError("pose estimate: the model has no matching network");
  if (full.rows() != ws.rows() || full.cols() != ws.cols())
    throw InputError(fmt::format("pose estimate: heightmap {}x{} (cols x rows) does not match the workspace {}x{}", full.cols(), full.rows(),
                                 ws.cols(), ws.rows()));
  const nn::DescriptorMap object = model.ObjectDescriptors(perception::ObjectHalf(full, ws));
  const nn::KitDescriptorSet kit = model.KitDescriptors(perception::KitHalf(full, ws));
  return EstimatePose(object, kit, object_mask, hole_mask, full, ws, model.info().network.downsample, options);
}

Json PoseEstimate::ToJson() const {
  Json cost = Json::array();
  for (double c : rotation_cost) cost.push_back(std::isfinite(c) ? Json(c) : Json());
  return {{"valid", valid},
          {"rotation", rotation},
          {"rotation_offset", rotation_offset},
          {"rotation_cost", cost},
          {"rotation_votes", rotation_votes},
          {"matches", matches},
          {"inliers", fit.inliers},
          {"rms_mm", fit.rms * 1e3},
          {"angle_deg", fit.angle * 180 / M_PI},
          {"t_mm", {fit.t.x() * 1e3, fit.t.y() * 1e3}},
          {"dz_mm", dz * 1e3}};
}

}  // namespace form2fit::planning
