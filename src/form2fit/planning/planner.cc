#include "form2fit/planning/planner.h"

#include <algorithm>
#include <cmath>
#include <limits>

#include <fmt/format.h>
#include <opencv2/imgproc.hpp>

#include "form2fit/common/error.h"
#include "form2fit/common/threads.h"
#include "form2fit/nn/inputs.h"
#include "form2fit/planning/pose_estimate.h"
#include "form2fit/planning/row_dots.h"
#include "form2fit/perception/heightmap_cues.h"
#include "form2fit/planning/shape_fit.h"

namespace form2fit::planning {

namespace {

using RowMatrix = Eigen::Matrix<float, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>;

/// Rows of descriptors at the given pixels ([n x d]); `ok[i]` false (row zero) for pixels
/// outside the image.
RowMatrix Gather(const nn::DescriptorMap& m, const std::vector<Eigen::Vector2i>& pixels, std::vector<bool>& ok) {
  RowMatrix out = RowMatrix::Zero(static_cast<Eigen::Index>(pixels.size()), m.dim);
  ok.assign(pixels.size(), false);
  for (size_t i = 0; i < pixels.size(); ++i) {
    const auto& p = pixels[i];
    if (p.x() < 0 || p.x() >= m.rows || p.y() < 0 || p.y() >= m.cols) continue;
    out.row(static_cast<Eigen::Index>(i)) = Eigen::Map<const Eigen::RowVectorXf>(m.at(p.x(), p.y()), m.dim);
    ok[i] = true;
  }
  return out;
}

float Sigmoid(float x) { return 1.f / (1.f + std::exp(-x)); }

Eigen::Vector2d CellOfPixel(const Eigen::Vector2i& px, int ds, int col0) {
  // The centre of the network pixel, in heightmap cells.
  return Eigen::Vector2d(px.x() * ds + ds / 2.0, col0 + px.y() * ds + ds / 2.0);
}

/// Per pick its best place and rotation, the kTopPairs best of those.
std::vector<PairScore> TopPairs(const MatchResult& m, const std::vector<Candidate>& picks, const std::vector<Candidate>& places, int ds,
                                int half_cols) {
  std::vector<PairScore> best;
  for (size_t i = 0; i < picks.size(); ++i) {
    PairScore s;
    s.distance = std::numeric_limits<double>::infinity();
    for (size_t k = 0; k < m.distances.size(); ++k) {
      Eigen::Index j = 0;
      const float d = m.distances[k].row(static_cast<Eigen::Index>(i)).minCoeff(&j);
      if (d < s.distance) {
        s.distance = d;
        s.rotation = static_cast<int>(k);
        s.place_rc = CellOfPixel(places[static_cast<size_t>(j)].pixel, ds, 0);
      }
    }
    if (!std::isfinite(s.distance)) continue;
    s.pick_rc = CellOfPixel(picks[i].pixel, ds, half_cols);
    best.push_back(s);
  }
  std::stable_sort(best.begin(), best.end(), [](const PairScore& a, const PairScore& b) { return a.distance < b.distance; });
  best.resize(std::min<size_t>(best.size(), kTopPairs));
  return best;
}

}  // namespace

cv::Mat PickMaskAt(const Eigen::Vector2d& pick_rc, const geometry::Workspace& ws, int ds) {
  const int r = static_cast<int>(std::floor(pick_rc.x())), c = static_cast<int>(std::floor(pick_rc.y())) - ws.half_cols();
  if (!(pick_rc.allFinite() && r >= 0 && r < ws.rows() && c >= 0 && c < ws.cols() - ws.half_cols()))
    throw InputError(fmt::format("--pick: ({}, {}) is not a cell of the object half (rows 0-{}, columns {}-{})", pick_rc.x(), pick_rc.y(),
                                 ws.rows() - 1, ws.half_cols(), ws.cols() - 1));
  cv::Mat mask = cv::Mat::zeros((ws.rows() + ds - 1) / ds, (ws.cols() - ws.half_cols() + ds - 1) / ds, CV_8UC1);
  mask.at<uint8_t>(std::min(r / ds, mask.rows - 1), std::min(c / ds, mask.cols - 1)) = 255;
  return mask;
}

std::vector<Candidate> SelectCandidates(const cv::Mat& logits, const PlannerOptions& o, const cv::Mat& mask, int top_k) {
  if (top_k <= 0) top_k = o.top_k;
  if (logits.empty() || logits.type() != CV_32FC1) throw InputError("planner: the map must be a non-empty CV_32FC1 image");
  if (!mask.empty() && (mask.size() != logits.size() || mask.type() != CV_8UC1))
    throw InputError(fmt::format("planner: mask is {}x{}, the map {}x{}", mask.rows, mask.cols, logits.rows, logits.cols));
  std::vector<Candidate> all;
  float best = 0;
  for (int r = 0; r < logits.rows; ++r)
    for (int c = 0; c < logits.cols; ++c) {
      if (!mask.empty() && !mask.at<uint8_t>(r, c)) continue;
      const float p = Sigmoid(logits.at<float>(r, c));
      all.push_back({Eigen::Vector2i(r, c), p});
      best = std::max(best, p);
    }
  // Ranked by logit: the probabilities of a confident map tie at 1.0f.
  std::stable_sort(all.begin(), all.end(), [&](const Candidate& a, const Candidate& b) {
    return logits.at<float>(a.pixel.x(), a.pixel.y()) > logits.at<float>(b.pixel.x(), b.pixel.y());
  });
  size_t keep = all.size();
  if (top_k > 0) {
    keep = std::min(keep, static_cast<size_t>(top_k));
  } else {
    const float floor = static_cast<float>(o.threshold_fraction) * best;
    keep = static_cast<size_t>(std::find_if(all.begin(), all.end(), [&](const Candidate& c) { return c.probability < floor; }) - all.begin());
  }
  keep = std::min(keep, static_cast<size_t>(std::max(1, o.max_candidates)));
  all.resize(std::min(keep, all.size()));
  return all;
}

cv::Mat FlatPickPixels(const perception::Heightmap& object, int ds, double pixel_size, double radius, double flatness, double min_height) {
  const cv::Mat flat = perception::FlatCells(object.height, radius, pixel_size, flatness, min_height);
  cv::Mat out = cv::Mat::zeros(object.rows() / ds, object.cols() / ds, CV_8UC1);
  for (int pr = 0; pr < out.rows; ++pr)
    for (int pc = 0; pc < out.cols; ++pc) out.at<uint8_t>(pr, pc) = flat.at<uint8_t>(pr * ds + ds / 2, pc * ds + ds / 2);
  return out;
}

cv::Mat FlatPickMask(const perception::Heightmap& half, int downsample, double pixel_size, const PlannerOptions& o, const cv::Mat& mask) {
  if (o.pick_flat_radius <= 0) return mask;
  for (const double radius : {o.pick_flat_radius, o.pick_flat_fallback_radius}) {
    if (radius <= 0) continue;
    const cv::Mat flat = FlatPickPixels(half, downsample, pixel_size, radius, o.pick_flatness, o.pick_min_height);
    const cv::Mat both = mask.empty() ? flat : (mask & flat);
    if (cv::countNonZero(both) > 0) return both;
  }
  return mask;
}

PatchWeights GridPatch(size_t picks, int radius) {
  PatchWeights out;
  out.offsets = {{0, 0}};
  if (radius > 0)
    for (int dr : {-radius, 0, radius})
      for (int dc : {-radius, 0, radius})
        if (dr || dc) out.offsets.emplace_back(dr, dc);
  out.weights = Eigen::MatrixXf::Ones(static_cast<Eigen::Index>(picks), static_cast<Eigen::Index>(out.offsets.size()));
  return out;
}

PatchWeights ObjectPatch(const std::vector<Candidate>& picks, const cv::Mat& regions, int radius, int stride) {
  if (regions.type() != CV_32SC1) throw InputError("planner: object regions must be CV_32SC1 labels");
  if (radius < 0 || stride < 1) throw InputError(fmt::format("planner: object patch radius {} and stride {} (need >= 0, >= 1)", radius, stride));
  PatchWeights out;
  out.squared = true;
  out.offsets = {{0, 0}};
  for (int dr = -radius / stride * stride; dr <= radius; dr += stride)
    for (int dc = -radius / stride * stride; dc <= radius; dc += stride)
      if ((dr || dc) && dr * dr + dc * dc <= radius * radius) out.offsets.emplace_back(dr, dc);
  out.weights = Eigen::MatrixXf::Zero(static_cast<Eigen::Index>(picks.size()), static_cast<Eigen::Index>(out.offsets.size()));
  auto label = [&](const Eigen::Vector2i& p) {
    return p.x() >= 0 && p.x() < regions.rows && p.y() >= 0 && p.y() < regions.cols ? regions.at<int32_t>(p.x(), p.y()) : 0;
  };
  for (size_t i = 0; i < picks.size(); ++i) {
    const int own = label(picks[i].pixel);
    const auto row = static_cast<Eigen::Index>(i);
    out.weights(row, 0) = 1;  // the pick itself counts even off a labelled region
    if (own == 0) continue;
    for (size_t o = 1; o < out.offsets.size(); ++o)
      if (label(picks[i].pixel + out.offsets[o]) == own) out.weights(row, static_cast<Eigen::Index>(o)) = 1;
  }
  return out;
}

double SubBinOffset(double before, double at, double after) {
  if (!std::isfinite(before) || !std::isfinite(at) || !std::isfinite(after)) return 0;
  const double curvature = before - 2 * at + after;
  if (!(curvature > 0)) return 0;
  return std::clamp(0.5 * (before - after) / curvature, -0.5, 0.5);
}

double InterpolatedPairDistance(const nn::DescriptorMap& object, const nn::DescriptorMap& kit, const Eigen::Vector2i& pick,
                                const PatchWeights& patch, size_t row, const Eigen::Vector2d& centre) {
  if (!(centre.x() >= 0 && centre.x() < kit.rows && centre.y() >= 0 && centre.y() < kit.cols)) return std::numeric_limits<double>::infinity();
  const int dim = object.dim;
  std::vector<float> b(static_cast<size_t>(dim));
  double sum = 0, total = 0;
  for (size_t o = 0; o < patch.offsets.size(); ++o) {
    const double w = patch.weights(static_cast<Eigen::Index>(row), static_cast<Eigen::Index>(o));
    if (!(w > 0)) continue;
    const Eigen::Vector2i a = pick + patch.offsets[o];
    const float* fa = a.x() >= 0 && a.x() < object.rows && a.y() >= 0 && a.y() < object.cols ? object.at(a.x(), a.y()) : nullptr;
    // Bilinear weights of the four pixels about the point (their centres at +0.5).
    const Eigen::Vector2d p = centre + patch.offsets[o].cast<double>() - Eigen::Vector2d(0.5, 0.5);
    const int r0 = static_cast<int>(std::floor(p.x())), c0 = static_cast<int>(std::floor(p.y()));
    const float fr = static_cast<float>(p.x() - r0), fc = static_cast<float>(p.y() - c0);
    std::fill(b.begin(), b.end(), 0.f);
    for (int dr = 0; dr <= 1; ++dr)
      for (int dc = 0; dc <= 1; ++dc) {
        const int r = r0 + dr, c = c0 + dc;
        if (r < 0 || r >= kit.rows || c < 0 || c >= kit.cols) continue;
        const float wk = (dr ? fr : 1.f - fr) * (dc ? fc : 1.f - fc);
        const float* fk = kit.at(r, c);
        for (int k = 0; k < dim; ++k) b[static_cast<size_t>(k)] += wk * fk[k];
      }
    double d2 = 0;
    for (int k = 0; k < dim; ++k) {
      const double x = (fa ? fa[k] : 0.f) - b[static_cast<size_t>(k)];
      d2 += x * x;
    }
    sum += w * (patch.squared ? d2 : std::sqrt(d2));
    total += w;
  }
  return total > 0 ? sum / total : std::numeric_limits<double>::infinity();
}

double PairDistanceAt(const nn::DescriptorMap& object, const nn::DescriptorMap& kit, const Eigen::Vector2i& pick, const PatchWeights& patch,
                      size_t row, const Eigen::Vector2i& centre) {
  // At a pixel's centre the bilinear weights are 1 on that pixel and 0 elsewhere.
  return InterpolatedPairDistance(object, kit, pick, patch, row, centre.cast<double>() + Eigen::Vector2d(0.5, 0.5));
}

Eigen::Vector2d SubPixelPlace(const nn::DescriptorMap& object, const nn::KitDescriptorSet& kit_set, const Eigen::Vector2i& pick,
                              const PatchWeights& patch, size_t row, const Eigen::Vector2i& place, int rotation) {
  // In the rotation's image: the pixel the place maps to and its eight neighbours; the refined
  // point is turned back into the kit window, then the half.
  const nn::DescriptorMap& kit = kit_set.rotations.at(static_cast<size_t>(rotation));
  const double angle = nn::RotationAngle(rotation, static_cast<int>(kit_set.rotations.size()));
  const Eigen::Vector2d centre = place.cast<double>() + Eigen::Vector2d(0.5, 0.5);
  const Eigen::Vector2d u = nn::RotatePoint(kit_set.window.ToWindow(centre), angle, kit.rows, kit.cols);
  Eigen::Vector2i c(static_cast<int>(std::floor(u.x())), static_cast<int>(std::floor(u.y())));
  auto at = [&](int dr, int dc) { return PairDistanceAt(object, kit, pick, patch, row, c + Eigen::Vector2i(dr, dc)); };
  // The image's pixels do not line up with the turned kit's: first the nearest of them with the
  // least distance (one step down from the mapped pixel), then the parabola about it.
  Eigen::Vector2i step(0, 0);
  double d0 = at(0, 0);
  for (int dr = -1; dr <= 1; ++dr)
    for (int dc = -1; dc <= 1; ++dc)
      if (const double d = at(dr, dc); d < d0) d0 = d, step = {dr, dc};
  c += step;
  const Eigen::Vector2d refined =
      c.cast<double>() + Eigen::Vector2d(0.5 + SubBinOffset(at(-1, 0), d0, at(1, 0)), 0.5 + SubBinOffset(at(0, -1), d0, at(0, 1)));
  return kit_set.window.FromWindow(nn::RotatePoint(refined, -angle, kit.rows, kit.cols));
}

namespace {

/// The least InterpolatedPairDistance about `start` in one rotation's image: over a grid of half
/// a pixel within 1.5 pixels of it, then of an eighth of a pixel within 3/8 of a pixel of the best
/// so far; the point and its distance.
std::pair<Eigen::Vector2d, double> SearchAbout(const nn::DescriptorMap& object, const nn::DescriptorMap& kit, const Eigen::Vector2i& pick,
                                               const PatchWeights& patch, size_t row, const Eigen::Vector2d& start) {
  Eigen::Vector2d best = start;
  double best_d = InterpolatedPairDistance(object, kit, pick, patch, row, start);
  for (const auto& [step, n] : {std::pair{0.5, 3}, std::pair{0.125, 3}}) {
    const Eigen::Vector2d about = best;
    for (int i = -n; i <= n; ++i)
      for (int j = -n; j <= n; ++j) {
        const Eigen::Vector2d u = about + step * Eigen::Vector2d(i, j);
        if (const double d = InterpolatedPairDistance(object, kit, pick, patch, row, u); d < best_d) best_d = d, best = u;
      }
  }
  return {best, best_d};
}

}  // namespace

RefinedPair RefinePair(const nn::DescriptorMap& object, const nn::KitDescriptorSet& kit_set, const Eigen::Vector2i& pick,
                       const PatchWeights& patch, size_t row, const Eigen::Vector2i& place, int rotation) {
  const int R = static_cast<int>(kit_set.rotations.size());
  const nn::KitWindow& window = kit_set.window;
  // Rotation k's refined place (kit half) and distance, searched about where `half` maps to.
  auto refine = [&](int k, const Eigen::Vector2d& half) {
    const nn::DescriptorMap& kit = kit_set.rotations.at(static_cast<size_t>((k + R) % R));
    const double angle = nn::RotationAngle((k + R) % R, R);
    const auto [u, d] = SearchAbout(object, kit, pick, patch, row, nn::RotatePoint(window.ToWindow(half), angle, kit.rows, kit.cols));
    return std::pair{window.FromWindow(nn::RotatePoint(u, -angle, kit.rows, kit.cols)), d};
  };
  RefinedPair out;
  out.rotation = rotation;
  auto [q, d] = refine(rotation, place.cast<double>() + Eigen::Vector2d(0.5, 0.5));
  double before = 0, after = 0;
  for (int move = 0;; ++move) {
    const auto lower = refine(out.rotation - 1, q), upper = refine(out.rotation + 1, q);
    before = lower.second;
    after = upper.second;
    if (move == kMaxRotationMoves || !(std::min(before, after) < d)) break;
    // The better neighbour, already refined about this place, becomes the rotation.
    std::tie(q, d) = before < after ? lower : upper;
    out.rotation = (out.rotation + (before < after ? -1 : 1) + R) % R;
  }
  out.place = q;
  out.distance = d;
  out.rotation_offset = SubBinOffset(before, d, after);
  return out;
}

MatchResult MatchCandidates(const nn::DescriptorMap& object, const nn::KitDescriptorSet& kit_set,
                            const std::vector<Candidate>& picks, const std::vector<Candidate>& places, int patch_radius) {
  return MatchCandidates(object, kit_set, picks, places, GridPatch(picks.size(), patch_radius));
}

MatchResult MatchCandidates(const nn::DescriptorMap& object, const nn::KitDescriptorSet& kit_set, const std::vector<Candidate>& picks,
                            const std::vector<Candidate>& places, const PatchWeights& patch) {
  MatchResult out;
  const std::vector<nn::DescriptorMap>& kit_rotations = kit_set.rotations;
  if (picks.empty() || places.empty() || kit_rotations.empty()) return out;
  const std::vector<Eigen::Vector2i>& offsets = patch.offsets;
  if (offsets.empty() || offsets.front() != Eigen::Vector2i(0, 0) || patch.weights.rows() != static_cast<Eigen::Index>(picks.size()) ||
      patch.weights.cols() != static_cast<Eigen::Index>(offsets.size()))
    throw InputError("planner: the patch must start at offset (0, 0) and weigh every pick x offset");
  const int R = static_cast<int>(kit_rotations.size());
  const float inf = std::numeric_limits<float>::infinity();
  // Object rows per offset; offsets no pick weighs are skipped.
  std::vector<RowMatrix> A(offsets.size());
  std::vector<Eigen::VectorXf> a2(offsets.size());
  std::vector<bool> used(offsets.size());
  std::vector<bool> pick_ok;
  for (size_t o = 0; o < offsets.size(); ++o) {
    used[o] = o == 0 || patch.weights.col(static_cast<Eigen::Index>(o)).sum() > 0;
    if (!used[o]) continue;
    std::vector<Eigen::Vector2i> px;
    for (const auto& c : picks) px.push_back(c.pixel + offsets[o]);
    std::vector<bool> ok;
    A[o] = Gather(object, px, ok);
    a2[o] = A[o].rowwise().squaredNorm();
    if (o == 0) pick_ok = ok;
  }
  const Eigen::VectorXf total = patch.weights.rowwise().sum();
  // For squared distances: the used offsets' weighted object rows side by side, their weights and
  // the weighted sum of the object rows' squared norms.
  std::vector<size_t> used_offsets;
  for (size_t o = 0; o < offsets.size(); ++o)
    if (used[o]) used_offsets.push_back(o);
  RowMatrix A_weighted;
  Eigen::MatrixXf W_used;
  Eigen::VectorXf weighted_a2;
  if (patch.squared) {
    const auto dim = static_cast<Eigen::Index>(object.dim), n = static_cast<Eigen::Index>(picks.size());
    A_weighted.resize(n, static_cast<Eigen::Index>(used_offsets.size()) * dim);
    W_used.resize(n, static_cast<Eigen::Index>(used_offsets.size()));
    weighted_a2 = Eigen::VectorXf::Zero(n);
    for (size_t u = 0; u < used_offsets.size(); ++u) {
      const size_t o = used_offsets[u];
      const Eigen::VectorXf w = patch.weights.col(static_cast<Eigen::Index>(o));
      W_used.col(static_cast<Eigen::Index>(u)) = w;
      A_weighted.middleCols(static_cast<Eigen::Index>(u) * dim, dim) = w.asDiagonal() * A[o];
      weighted_a2 += w.cwiseProduct(a2[o]);
    }
  }
  for (const nn::DescriptorMap& kit : kit_rotations)
    if (kit.dim != object.dim) throw InputError("planner: object and kit descriptors differ in length");
  // Each rotation's distances and its least one (pick, place), the rotations spread over the
  // inference threads; the least over rotations is taken after, in order (the first wins a tie).
  struct Least {
    float distance;
    Eigen::Index pick = -1, place = -1;
  };
  std::vector<Least> least(static_cast<size_t>(R), Least{inf});
  out.distances.resize(R);
  ParallelFor(R, InferenceThreads(), [&](int k) {
    const nn::DescriptorMap& kit = kit_rotations[k];
    const double angle = nn::RotationAngle(k, R);
    std::vector<Eigen::Vector2i> centre_px;
    for (const auto& c : places) {
      const Eigen::Vector2d u = nn::RotatePoint(kit_set.window.ToWindow(c.pixel.cast<double>() + Eigen::Vector2d(0.5, 0.5)), angle, kit.rows, kit.cols);
      centre_px.emplace_back(static_cast<int>(std::floor(u.x())), static_cast<int>(std::floor(u.y())));
    }
    Eigen::MatrixXf& d = out.distances[k];
    d = Eigen::MatrixXf::Zero(static_cast<Eigen::Index>(picks.size()), static_cast<Eigen::Index>(places.size()));
    std::vector<bool> place_ok;
    if (patch.squared) {
      // Squared distances sum over offsets: sum_o w |a_o|^2 + sum_o w |b_o|^2 - 2 sum_o w a_o.b_o,
      // the last one product of the weighted object rows and the kit rows of every used offset
      // laid side by side, the middle one of the weights and the kit rows' squared norms.
      // Gathered place by place straight into the side-by-side rows (zero outside the image).
      const int dim = object.dim;
      const size_t U = used_offsets.size();
      RowMatrix B_all(static_cast<Eigen::Index>(places.size()), static_cast<Eigen::Index>(U) * dim);
      Eigen::MatrixXf b2(static_cast<Eigen::Index>(U), static_cast<Eigen::Index>(places.size()));
      place_ok.assign(places.size(), false);
      for (size_t j = 0; j < places.size(); ++j) {
        float* row = B_all.row(static_cast<Eigen::Index>(j)).data();
        for (size_t u = 0; u < U; ++u) {
          const Eigen::Vector2i p = centre_px[j] + offsets[used_offsets[u]];
          if (p.x() < 0 || p.x() >= kit.rows || p.y() < 0 || p.y() >= kit.cols) {
            std::fill(row + u * dim, row + (u + 1) * dim, 0.f);
            continue;
          }
          const float* b = kit.at(p.x(), p.y());
          std::copy(b, b + dim, row + u * dim);
          if (u == 0) place_ok[j] = true;  // offset (0, 0), the place itself
        }
      }
      for (size_t u = 0; u < U; ++u)
        b2.row(static_cast<Eigen::Index>(u)) =
            B_all.middleCols(static_cast<Eigen::Index>(u) * dim, dim).rowwise().squaredNorm().transpose();
      // The products straight into d (picks x places, column-major), then scaled in place.
      RowDots(A_weighted.data(), static_cast<int>(A_weighted.rows()), B_all.data(), static_cast<int>(B_all.rows()),
              static_cast<int>(B_all.cols()), d.data());
      d = (-2.f * d).colwise() + weighted_a2;
      d += W_used * b2;
      d = d.cwiseMax(0.f);
    } else {
      for (size_t o = 0; o < offsets.size(); ++o) {
        if (!used[o]) continue;
        // In rotation k's image the kit is turned like the object, so the same offset applies.
        std::vector<Eigen::Vector2i> px;
        for (const auto& c : centre_px) px.push_back(c + offsets[o]);
        std::vector<bool> ok;
        const RowMatrix B = Gather(kit, px, ok);
        if (o == 0) place_ok = ok;
        // ||a - b||^2 = |a|^2 + |b|^2 - 2 a.b, all pairs at once.
        Eigen::MatrixXf d2 = (-2.f * (A[o] * B.transpose())).colwise() + a2[o];
        d2.rowwise() += B.rowwise().squaredNorm().transpose();
        d += patch.weights.col(static_cast<Eigen::Index>(o)).asDiagonal() * d2.cwiseMax(0.f).cwiseSqrt();
      }
    }
    d = total.cwiseInverse().asDiagonal() * d;
    for (size_t i = 0; i < picks.size(); ++i)
      if (!pick_ok[i]) d.row(static_cast<Eigen::Index>(i)).setConstant(inf);
    for (size_t j = 0; j < places.size(); ++j)
      if (!place_ok[j]) d.col(static_cast<Eigen::Index>(j)).setConstant(inf);
    Least& l = least[static_cast<size_t>(k)];
    l.distance = d.minCoeff(&l.pick, &l.place);
  });
  float best = inf;
  for (int k = 0; k < R; ++k) {
    const Least& l = least[static_cast<size_t>(k)];
    if (l.distance < best) {
      best = l.distance;
      out.pick = static_cast<int>(l.pick);
      out.place = static_cast<int>(l.place);
      out.rotation = k;
      out.distance = l.distance;
    }
  }
  return out;
}

namespace {

/// A (row, col) of the full grid moved onto the kit half (the place must stay on it).
Eigen::Vector2d OnKitHalf(const Eigen::Vector2d& rc, const geometry::Workspace& ws) {
  return {std::clamp(rc.x(), 0.0, ws.rows() - 1e-6), std::clamp(rc.y(), 0.0, ws.half_cols() - 1e-6)};
}

/// The cells (kit half, heightmap grid) of network-pixel candidates.
cv::Mat PlaceCellMask(const std::vector<Candidate>& places, int ds, int rows, int cols) {
  cv::Mat mask = cv::Mat::zeros(rows, cols, CV_8UC1);
  for (const auto& c : places) cv::rectangle(mask, cv::Rect(c.pixel.y() * ds, c.pixel.x() * ds, ds, ds), cv::Scalar(255), cv::FILLED);
  return mask;
}

// The whole object against the hole at the chosen place: the object's cells (the raised
// connected region under the pick) and the kit cells within the object's reach of the place that
// are recessed place candidates go through EstimatePose; its rigid fit decides the turn and where
// the pick point lands.
void RefineByPoseFit(Plan& plan, const nn::DescriptorMap& obj_desc, const nn::KitDescriptorSet& kit_set, const perception::Heightmap& full,
                     const perception::Heightmap& kit, const cv::Mat& object_mask, const geometry::Workspace& ws, int ds, const PlannerOptions& o) {
  const int half = ws.half_cols();
  double reach = 0;
  for (int r = 0; r < object_mask.rows; ++r)
    for (int c = 0; c < object_mask.cols; ++c)
      if (object_mask.at<uint8_t>(r, c)) reach = std::max(reach, std::hypot(r + 0.5 - plan.pick_rc.x(), c + 0.5 + half - plan.pick_rc.y()));
  reach += o.pose_fit_margin;
  cv::Mat region = cv::Mat::zeros(ws.rows(), half, CV_8UC1);
  cv::circle(region, cv::Point(static_cast<int>(plan.place_rc.y()), static_cast<int>(plan.place_rc.x())), static_cast<int>(std::ceil(reach)),
             cv::Scalar(255), cv::FILLED);
  // Only where the object can go: place candidates (the place network's answer) that are
  // recessed below the kit's top (a heightmap cue: not the rim around a hole).
  region &= PlaceCellMask(plan.places, ds, ws.rows(), half) & perception::RecessedCells(kit, o.pose_fit_recess);
  PoseEstimateOptions po;
  po.ransac.inlier_threshold = ds * ws.pixel_size() * 1.5;
  const PoseEstimate e = EstimatePose(obj_desc, kit_set, object_mask, region, full, ws, ds, po);
  plan.pose_fit_inliers = e.fit.inliers;
  plan.pose_fit_matches = e.matches;
  if (!e.valid) return;
  plan.pose_fit_turn_change = std::abs(geometry::WrapAngle(e.fit.angle - plan.theta));
  if (plan.pose_fit_turn_change > o.pose_fit_max_turn) return;
  plan.rotation = e.rotation;
  plan.theta = geometry::WrapAngle(e.fit.angle);
  plan.place_rc = OnKitHalf(ws.CellOf(e.fit.Apply(plan.p_W.head<2>())), ws);
  plan.pose_fitted = true;
}

}  // namespace

void PlannerOptions::Validate() const {
  if (!(threshold_fraction >= 0 && threshold_fraction <= 1))
    throw InputError(fmt::format("--threshold: must be in [0, 1], got {}", threshold_fraction));
  if (top_k < 0) throw InputError(fmt::format("--top-k: must be >= 0, got {}", top_k));
  if (pick_top_k < 0) throw InputError(fmt::format("--pick-top-k: must be >= 0, got {}", pick_top_k));
  if (patch_radius < 0) throw InputError(fmt::format("--patch-radius: must be >= 0, got {}", patch_radius));
  if (!(object_patch_radius >= 0)) throw InputError(fmt::format("--object-patch-radius-mm: must be >= 0, got {}", object_patch_radius * 1e3));
  if (!(object_patch_stride > 0)) throw InputError(fmt::format("object_patch_stride: must be > 0, got {}", object_patch_stride));
  if (!(pose_fit_max_turn >= 0 && pose_fit_max_turn <= M_PI))
    throw InputError(fmt::format("--pose-fit-max-turn-deg: must be in [0, 180], got {}", pose_fit_max_turn * 180 / M_PI));
  if (!(pick_flat_radius >= 0)) throw InputError(fmt::format("--pick-flat-radius-mm: must be >= 0, got {}", pick_flat_radius * 1e3));
  if (!(pick_flat_fallback_radius >= 0))
    throw InputError(fmt::format("--pick-flat-fallback-radius-mm: must be >= 0, got {}", pick_flat_fallback_radius * 1e3));
  if (!(shape.turn_margin >= 0)) throw InputError(fmt::format("--shape-margin-mm: must be >= 0, got {}", shape.turn_margin * 1e3));
  if (!(shape.half_turn_margin >= 0))
    throw InputError(fmt::format("--shape-half-turn-margin-mm: must be >= 0, got {}", shape.half_turn_margin * 1e3));
  if (!(shape.min_hole >= 0)) throw InputError(fmt::format("--shape-min-hole: must be >= 0, got {}", shape.min_hole));
  if (!(shape.max_hole >= 0)) throw InputError(fmt::format("--shape-max-hole: must be >= 0, got {}", shape.max_hole));
  if (shape.turns < 1) throw InputError(fmt::format("--shape-turns: must be >= 1, got {}", shape.turns));
}

namespace {

void CheckGrids(const nn::Model& model, const perception::Heightmap& full, const geometry::Workspace& ws) {
  if (full.rows() != ws.rows() || full.cols() != ws.cols())
    throw InputError(fmt::format("planner: heightmap is {}x{}, the workspace grid {}x{}", full.rows(), full.cols(), ws.rows(), ws.cols()));
  if (!geometry::SameGrid(model.info().workspace, ws.config()))
    throw InputError(fmt::format("planner: the model was trained on {}, the heightmap is on {}", geometry::DescribeGrid(model.info().workspace),
                                 geometry::DescribeGrid(ws.config())));
}

}  // namespace

NetworkOutputs RunNetworks(const nn::Model& model, const perception::Heightmap& full, const geometry::Workspace& ws) {
  CheckGrids(model, full, ws);
  const perception::Heightmap kit = perception::KitHalf(full, ws), object = perception::ObjectHalf(full, ws);
  NetworkOutputs out;
  out.suction_logits = model.SuctionLogits(object);
  out.place_logits = model.PlaceLogits(kit);
  out.object = model.ObjectDescriptors(object);
  out.kit = model.KitDescriptors(kit);
  return out;
}

Plan PlanStep(const nn::Model& model, const perception::Heightmap& full, const geometry::Workspace& ws, const PlannerOptions& o) {
  o.Validate();
  return PlanStep(model, full, ws, o, RunNetworks(model, full, ws));
}

Plan PlanStep(const nn::Model& model, const perception::Heightmap& full, const geometry::Workspace& ws, const PlannerOptions& o,
              const NetworkOutputs& net) {
  o.Validate();
  CheckGrids(model, full, ws);
  const perception::Heightmap kit = perception::KitHalf(full, ws), object = perception::ObjectHalf(full, ws);
  const int ds = model.info().network.downsample;
  Plan plan;
  plan.suction_logits = net.suction_logits;
  plan.place_logits = net.place_logits;
  // The object half's heights at network resolution (the network input's height channel), for the
  // heightmap cues below.
  cv::Mat object_input[2];
  cv::split(nn::NetworkInput(object, ds), object_input);
  const cv::Mat& object_heights = object_input[1];
  cv::Mat pick_mask = o.pick_mask;
  if (o.pick_min_height > 0) {
    // Only raised pixels (a heightmap cue): the suction map alone, saturated over much of the
    // half, lets the matching choose a pick on the bare table.
    const cv::Mat raised = object_heights > o.pick_min_height;
    pick_mask = pick_mask.empty() ? raised : (pick_mask & raised);
  }
  // Only where a cup can seal (a heightmap cue), unless that leaves nothing.
  pick_mask = FlatPickMask(object, ds, ws.pixel_size(), o, pick_mask);
  plan.picks = SelectCandidates(plan.suction_logits, o, pick_mask, o.pick_top_k);
  plan.places = SelectCandidates(plan.place_logits, o, o.place_mask);
  const nn::DescriptorMap& obj_desc = net.object;
  const nn::KitDescriptorSet& kit_set = net.kit;
  PatchWeights patch;
  if (o.object_patch_radius > 0) {
    // The object's regions at network resolution (a heightmap cue, the rule of the pose fit's
    // object mask below).
    const cv::Mat regions = perception::RaisedRegions(object_heights, o.pose_fit_min_height);
    const double pixel = ds * ws.pixel_size();
    patch = ObjectPatch(plan.picks, regions, static_cast<int>(std::lround(o.object_patch_radius / pixel)),
                        std::max(1, static_cast<int>(std::lround(o.object_patch_stride / pixel))));
  } else {
    patch = GridPatch(plan.picks.size(), o.patch_radius);
  }
  const MatchResult m = MatchCandidates(obj_desc, kit_set, plan.picks, plan.places, patch);
  if (m.pick < 0) return plan;
  plan.valid = true;
  plan.top_pairs = TopPairs(m, plan.picks, plan.places, ds, ws.half_cols());
  plan.rotation = plan.pair_rotation = m.rotation;
  plan.distance = m.distance;
  const int R = model.info().network.rotations;
  if (R % 2 == 0) plan.half_turn_distance = m.distances[(m.rotation + R / 2) % R].row(m.pick).minCoeff();
  RefinedPair refined;
  if (o.fine_search) {
    refined = RefinePair(obj_desc, kit_set, plan.picks[m.pick].pixel, patch, static_cast<size_t>(m.pick), plan.places[m.place].pixel, m.rotation);
    plan.rotation = refined.rotation;
    if (o.sub_bin_turn) plan.rotation_offset = refined.rotation_offset;
  } else if (o.sub_bin_turn) {
    auto at = [&](int k) { return static_cast<double>(m.distances[(k + R) % R](m.pick, m.place)); };
    plan.rotation_offset = SubBinOffset(at(m.rotation - 1), at(m.rotation), at(m.rotation + 1));
  }
  plan.theta = -(nn::RotationAngle(plan.rotation, R) + plan.rotation_offset * 2 * M_PI / R);
  plan.theta = geometry::WrapAngle(plan.theta);
  plan.pick_rc = CellOfPixel(plan.picks[m.pick].pixel, ds, ws.half_cols());
  plan.place_rc = CellOfPixel(plan.places[m.place].pixel, ds, 0);
  if (o.fine_search && o.sub_pixel_place) {
    plan.place_offset = refined.place - (plan.places[m.place].pixel.cast<double>() + Eigen::Vector2d(0.5, 0.5));
    plan.place_rc = OnKitHalf(refined.place * ds, ws);
  } else if (o.sub_pixel_place) {
    const Eigen::Vector2d centre = plan.places[m.place].pixel.cast<double>() + Eigen::Vector2d(0.5, 0.5);
    const Eigen::Vector2d half_px = SubPixelPlace(obj_desc, kit_set, plan.picks[m.pick].pixel, patch, static_cast<size_t>(m.pick),
                                                  plan.places[m.place].pixel, m.rotation);
    plan.place_offset = half_px - centre;
    plan.place_rc = OnKitHalf(half_px * ds, ws);
  }
  plan.p_W = perception::SurfacePoint(full, ws, plan.pick_rc);
  // The object under the pick: its raised region on the object half's grid.
  const cv::Mat object_mask = perception::RaisedRegionAt(object.height, static_cast<int>(plan.pick_rc.x()),
                                                         static_cast<int>(plan.pick_rc.y()) - ws.half_cols(), o.pose_fit_min_height);
  if (o.pose_fit && !object_mask.empty()) RefineByPoseFit(plan, obj_desc, kit_set, full, kit, object_mask, ws, ds, o);
  const std::vector<Eigen::Vector2d> footprint = perception::FootprintOf(object_mask, ws, ws.half_cols());
  // The W point of the place, continuous (row, col) of the grid.
  auto place_W = [&] { return ws.CellCenter(plan.place_rc.x() - 0.5, plan.place_rc.y() - 0.5); };
  if (o.shape_fit && !footprint.empty()) {
    plan.shape_fit = FitShape(footprint, plan.p_W.head<2>(), plan.theta, place_W(), kit, ws, o.shape);
    if (plan.shape_fit.valid) {
      plan.theta = plan.shape_fit.theta;
      plan.place_rc = OnKitHalf(ws.CellOf(plan.shape_fit.q), ws);
    }
  }
  plan.q_W = perception::SurfacePoint(full, ws, plan.place_rc);
  const Eigen::Rotation2Dd turn(plan.theta);
  const Eigen::Vector2d q = place_W();
  for (const auto& w : footprint) plan.landing_rc.push_back(ws.CellOf(q + turn * (w - plan.p_W.head<2>())));
  return plan;
}

Json Plan::ToJson() const {
  Json j = {{"valid", valid}, {"pick_candidates", picks.size()}, {"place_candidates", places.size()}};
  if (!valid) return j;
  j["p_rc"] = {pick_rc.x(), pick_rc.y()};
  j["q_rc"] = {place_rc.x(), place_rc.y()};
  j["p_W_mm"] = {p_W.x() * 1e3, p_W.y() * 1e3, p_W.z() * 1e3};
  j["q_W_mm"] = {q_W.x() * 1e3, q_W.y() * 1e3, q_W.z() * 1e3};
  j["theta_rad"] = theta;
  j["theta_deg"] = theta * 180 / M_PI;
  j["rotation_index"] = rotation;
  j["pair_rotation_index"] = pair_rotation;
  j["rotation_offset_bins"] = rotation_offset;
  j["place_offset_px"] = {place_offset.x(), place_offset.y()};
  j["pose_fit"] = {{"applied", pose_fitted}, {"matches", pose_fit_matches}, {"inliers", pose_fit_inliers}};
  if (std::isfinite(pose_fit_turn_change)) j["pose_fit"]["turn_change_deg"] = pose_fit_turn_change * 180 / M_PI;
  j["shape_fit"] = shape_fit.ToJson();
  j["distance"] = distance;
  if (std::isfinite(half_turn_distance)) j["half_turn_distance"] = half_turn_distance;
  j["pick_probability"] = picks.empty() ? 0.0 : picks.front().probability;
  j["place_probability"] = places.empty() ? 0.0 : places.front().probability;
  Json pairs = Json::array();
  for (const PairScore& s : top_pairs)
    pairs.push_back({{"p_rc", {s.pick_rc.x(), s.pick_rc.y()}}, {"q_rc", {s.place_rc.x(), s.place_rc.y()}}, {"rotation_index", s.rotation},
                     {"distance", s.distance}});
  j["top_pairs"] = pairs;
  return j;
}

cv::Mat DrawPlan(const Plan& plan, const perception::Heightmap& full, const geometry::Workspace& ws, int ds) {
  constexpr int kScale = 2;
  cv::Mat gray, bgr;
  cv::resize(full.gray, gray, cv::Size(), kScale, kScale, cv::INTER_NEAREST);
  cv::cvtColor(gray, bgr, cv::COLOR_GRAY2BGR);
  cv::line(bgr, {ws.half_cols() * kScale, 0}, {ws.half_cols() * kScale, bgr.rows}, {80, 80, 80}, 1);
  auto to_px = [&](const Eigen::Vector2d& rc) { return cv::Point(static_cast<int>(rc.y() * kScale), static_cast<int>(rc.x() * kScale)); };
  for (const auto& c : plan.picks)
    cv::circle(bgr, to_px(CellOfPixel(c.pixel, ds, ws.half_cols())), 1, {0, 160, 255}, cv::FILLED);
  for (const auto& c : plan.places) cv::circle(bgr, to_px(CellOfPixel(c.pixel, ds, 0)), 1, {255, 160, 0}, cv::FILLED);
  if (plan.valid) {
    // The landing footprint's outline.
    cv::Mat landing = cv::Mat::zeros(full.rows(), full.cols(), CV_8UC1);
    for (const auto& rc : plan.landing_rc) {
      const int r = static_cast<int>(rc.x()), c = static_cast<int>(rc.y());
      if (r >= 0 && r < landing.rows && c >= 0 && c < landing.cols) landing.at<uint8_t>(r, c) = 255;
    }
    cv::morphologyEx(landing, landing, cv::MORPH_CLOSE, cv::Mat());
    std::vector<std::vector<cv::Point>> outline;
    cv::findContours(landing, outline, cv::RETR_EXTERNAL, cv::CHAIN_APPROX_SIMPLE);
    for (auto& contour : outline)
      for (auto& pt : contour) pt = pt * kScale + cv::Point(kScale / 2, kScale / 2);
    cv::polylines(bgr, outline, true, {0, 220, 0}, 1, cv::LINE_AA);
    const cv::Point p = to_px(plan.pick_rc), q = to_px(plan.place_rc);
    cv::circle(bgr, p, 6 * kScale / 2, {0, 0, 255}, 2);
    cv::drawMarker(bgr, q, {0, 255, 0}, cv::MARKER_CROSS, 8 * kScale, 2);
    // The turn: a line from q at angle theta (counter-clockwise in (col, row)).
    const cv::Point tip = q + cv::Point(static_cast<int>(20 * kScale * std::cos(plan.theta)), static_cast<int>(20 * kScale * std::sin(plan.theta)));
    cv::arrowedLine(bgr, q, tip, {0, 255, 0}, 1);
    cv::line(bgr, p, q, {0, 200, 255}, 1);
    cv::putText(bgr, fmt::format("theta {:.0f} deg  d {:.2f}", plan.theta * 180 / M_PI, plan.distance), {6, 18}, cv::FONT_HERSHEY_SIMPLEX, 0.5,
                {0, 255, 0}, 1);
  }
  return bgr;
}

cv::Mat DrawMaps(const Plan& plan, const geometry::Workspace& ws) {
  auto heat = [&](const cv::Mat& logits) {
    cv::Mat p(logits.size(), CV_32FC1);
    for (int r = 0; r < logits.rows; ++r)
      for (int c = 0; c < logits.cols; ++c) p.at<float>(r, c) = Sigmoid(logits.at<float>(r, c));
    cv::Mat u8, color;
    p.convertTo(u8, CV_8UC1, 255);
    cv::resize(u8, u8, cv::Size(ws.half_cols(), ws.rows()), 0, 0, cv::INTER_NEAREST);
    cv::applyColorMap(u8, color, cv::COLORMAP_JET);
    return color;
  };
  cv::Mat out;
  cv::hconcat(heat(plan.place_logits), heat(plan.suction_logits), out);
  return out;
}

PlannerOptions PlannerPreset(const std::string& name) {
  PlannerOptions o;
  if (name == "full") return o;
  if (name == "paper") {
    o.pose_fit = false;
    o.shape_fit = false;
    o.pick_flat_radius = o.pick_flat_fallback_radius = 0;
    return o;
  }
  throw InputError(fmt::format("--planner: unknown planner '{}' (known: paper, full)", name));
}

}  // namespace form2fit::planning
