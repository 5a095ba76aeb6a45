#include "form2fit/nn/trainer.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <fstream>
#include <map>
#include <memory>
#include <numeric>
#include <set>
#include <sstream>

#include <fmt/format.h>

#include "form2fit/common/error.h"
#include "form2fit/common/statistics.h"
#include "form2fit/common/progress.h"
#include "form2fit/common/random.h"
#include "form2fit/common/version.h"
#include "form2fit/nn/checkpoint.h"
#include "form2fit/nn/inputs.h"
#include "form2fit/nn/losses.h"
#include "form2fit/nn/model.h"
#include "form2fit/nn/networks.h"
#include "form2fit/nn/process_group.h"
#include "form2fit/nn/torch_archive.h"
#include "form2fit/nn/training_data.h"

namespace form2fit::nn {

namespace fs = std::filesystem;

namespace {

/// Network pixels: a kit pixel nearer than this to an object pixel's true partner (in the same
/// kit image) is no non-match of it.
constexpr double kNonMatchSeparation = 2;

const std::vector<std::string> kNetOrder = {"suction", "place", "matching"};
/// Validation metrics in the CSV log, in column order (empty where a network has none).
const std::vector<std::string> kMetricColumns = {"top1",           "top1_kit",          "top1_object",
                                                 "top1_strict",    "rotation_exact",    "rotation_within_one",
                                                 "rotation_exact_consensus", "rotation_within_one_consensus",
                                                 "match_error_mm_median", "flip_resolved",
                                                 "flip_resolved_consensus", "plan_rotation_within_one", "plan_flipped",
                                                 "plan_any_place_rotation_within_one"};

using Clock = std::chrono::steady_clock;

double Seconds(Clock::time_point since) { return std::chrono::duration<double>(Clock::now() - since).count(); }

torch::Device DeviceOf(const std::string& name) {
  if (name == "cpu") return torch::kCPU;
  if (name == "cuda") {
    if (!torch::cuda::is_available())
      throw InputError("--device: cuda: this libtorch has no CUDA support or no GPU is visible (build against a CUDA libtorch with -DTorch_DIR)");
    return torch::kCUDA;
  }
  throw InputError(fmt::format("--device: unknown device \"{}\" (cpu or cuda)", name));
}

int NetIndex(const std::string& net) {
  const auto it = std::find(kNetOrder.begin(), kNetOrder.end(), net);
  if (it == kNetOrder.end()) throw InputError(fmt::format("--nets: unknown network \"{}\" (suction, place, matching)", net));
  return static_cast<int>(it - kNetOrder.begin());
}

/// At most `max` of `v`, spread evenly over it rather than its first entries (sequences).
template <typename T>
std::vector<T> Spread(const std::vector<T>& v, int max) {
  if (static_cast<int>(v.size()) <= max) return v;
  std::vector<T> out;
  for (int i = 0; i < max; ++i) out.push_back(v[i * v.size() / max]);
  return out;
}

/// Raw inputs -> normalised batch on the device.
torch::Tensor Prepare(const torch::Tensor& raw, const Normalisation& norm, const NetworkOptions& net, const torch::Device& device) {
  return Normalise(raw.to(device), norm, net.channels_last);
}

/// [N, d, H, W] descriptors -> [N * H * W, d] rows addressed by Flat().
torch::Tensor DescriptorRows(const torch::Tensor& desc) {
  return desc.permute({0, 2, 3, 1}).reshape({-1, desc.size(1)});
}

torch::Tensor Gather(const torch::Tensor& rows, const std::vector<int64_t>& index) {
  const torch::Tensor i = torch::tensor(index, torch::kInt64).to(rows.device());
  return rows.index_select(0, i);
}

Json Ratio(int hits, int n) { return n > 0 ? Json(static_cast<double>(hits) / n) : Json(nullptr); }

// ---------------------------------------------------------------------------------------------
// Validation

Json ValidateMaps(Fcn& net, const std::vector<const MapSample*>& samples, bool place, const Normalisation& norm,
                  const NetworkOptions& o, const torch::Device& device) {
  torch::NoGradGuard no_grad;
  net->eval();
  int hits = 0, n = 0, hits_kit = 0, n_kit = 0, hits_obj = 0, n_obj = 0, hits_strict = 0, n_strict = 0;
  for (const MapSample* s : samples) {
    if (cv::countNonZero(s->valid) == 0) continue;  // the full kit: nothing valid to hit
    const torch::Tensor logits = net(Prepare(InputTensor({s->input}), norm, o, device)).to(torch::kCPU).contiguous();
    const int w = static_cast<int>(logits.size(3));
    const int64_t best = logits.reshape({-1}).argmax().item<int64_t>();
    const int r = static_cast<int>(best / w), c = static_cast<int>(best % w);
    const bool hit = s->valid.at<uint8_t>(r, c) != 0;
    hits += hit;
    ++n;
    if (s->kit_half) {
      hits_kit += hit;
      ++n_kit;
    } else {
      hits_obj += hit;
      ++n_obj;
    }
    if (!s->strict.empty() && cv::countNonZero(s->strict) > 0) {
      hits_strict += s->strict.at<uint8_t>(r, c) != 0;
      ++n_strict;
    }
  }
  net->train();
  Json m = {{"images", n}, {"top1", Ratio(hits, n)}};
  if (place) {
    m["top1_strict"] = Ratio(hits_strict, n_strict);
  } else {
    m["top1_kit"] = Ratio(hits_kit, n_kit);
    m["top1_object"] = Ratio(hits_obj, n_obj);
  }
  return m;
}

/// The centre of a pair's hole: the mean of the correspondences' kit ends (kit-half rc).
Eigen::Vector2d HoleCentre(const MatchSample& s) {
  Eigen::Vector2d sum = Eigen::Vector2d::Zero();
  for (const auto& c : s.correspondences) sum += c.first;
  return s.correspondences.empty() ? sum : Eigen::Vector2d(sum / static_cast<double>(s.correspondences.size()));
}

int CircularDistance(int a, int b, int n) {
  const int d = std::abs(a - b) % n;
  return std::min(d, n - d);
}

Json ValidateMatching(Fcn& net, const std::vector<const MatchSample*>& samples, const Normalisation& norm, const NetworkOptions& o,
                      const geometry::Workspace& ws, const torch::Device& device, uint64_t seed) {
  torch::NoGradGuard no_grad;
  net->eval();
  const int R = o.rotations, ds = o.downsample;
  std::vector<double> angles(R);
  for (int k = 0; k < R; ++k) angles[k] = RotationAngle(k, R);
  int exact = 0, within = 0, pixels = 0, exact_c = 0, within_c = 0, pairs = 0;
  int flip_resolved = 0, flip_pixels = 0, flip_resolved_c = 0, flip_pairs = 0, plan_within = 0, plan_flipped = 0, plan_pairs = 0, plan_any_within = 0;
  std::vector<double> errors_mm;
  Rng rng = MakeRng(seed, 0);
  for (const MatchSample* s : samples) {
    const int h = s->object.rows, w = s->object.cols;
    const KitWindow win = FindKitWindow(s->kit);
    const int S = win.size;
    const torch::Tensor obj_rows =
        DescriptorRows(net(Prepare(InputTensor({o.fine_input ? s->object_fine : s->object}), norm, o, device))).to(torch::kCPU).contiguous();
    const cv::Mat kit = KitWindowImage(s->kit, o.fine_input ? s->kit_fine : cv::Mat(), win, o.downsample);
    const torch::Tensor raw_kit = InputTensor(std::vector<cv::Mat>(R, kit));
    const torch::Tensor kit_rows = DescriptorRows(net(Prepare(RotateImages(raw_kit, angles), norm, o, device))).to(torch::kCPU).contiguous();
    const int truth = NearestRotation(s->theta, R), flip = (truth + R / 2) % R;
    const Eigen::Vector2d hole_centre = HoleCentre(*s);
    double flip_true_sum = 0, flip_false_sum = 0;
    int flip_counted = 0;
    // Up to 100 correspondences spread over the pair.
    const size_t n = s->correspondences.size();
    const size_t stride = std::max<size_t>(1, n / 100);
    std::vector<double> total(R, 0.0);
    std::vector<int> counted(R, 0);
    std::vector<std::pair<int64_t, int64_t>> error_queries;  // object row, true kit row (image `truth`)
    for (size_t i = 0; i < n; i += stride) {
      const auto& [kit_rc, object_rc] = s->correspondences[i];
      int orow, ocol;
      if (!PixelOf(ToNetworkRc(object_rc, ds), h, w, orow, ocol)) continue;
      const torch::Tensor a = obj_rows[Flat(0, orow, ocol, h, w)];
      std::vector<double> d(R, std::numeric_limits<double>::infinity());
      for (int k = 0; k < R; ++k) {
        int kr, kc;
        if (!PixelOf(RotatePoint(win.ToWindow(ToNetworkRc(kit_rc, ds)), angles[k], S, S), S, S, kr, kc)) continue;
        d[k] = (a - kit_rows[Flat(k, kr, kc, S, S)]).pow(2).sum().sqrt().item<double>();
        total[k] += d[k];
        ++counted[k];
        if (k == truth) error_queries.emplace_back(Flat(0, orow, ocol, h, w), Flat(k, kr, kc, S, S));
      }
      // The flipped candidate (the training's flip non-match): the partner reflected through the
      // hole's centre, in the half-turned image.
      int fr, fc;
      if (R % 2 == 0 && std::isfinite(d[truth]) &&
          PixelOf(RotatePoint(win.ToWindow(ToNetworkRc(2 * hole_centre - kit_rc, ds)), angles[flip], S, S), S, S, fr, fc)) {
        const double d_flip = (a - kit_rows[Flat(flip, fr, fc, S, S)]).pow(2).sum().sqrt().item<double>();
        flip_resolved += d[truth] < d_flip;
        ++flip_pixels;
        flip_true_sum += d[truth];
        flip_false_sum += d_flip;
        ++flip_counted;
      }
      const int best = static_cast<int>(std::min_element(d.begin(), d.end()) - d.begin());
      if (!std::isfinite(d[best])) continue;
      exact += best == truth;
      within += CircularDistance(best, truth, R) <= 1;
      ++pixels;
    }
    if (flip_counted > 0) {
      flip_resolved_c += flip_true_sum < flip_false_sum;
      ++flip_pairs;
    }
    // The planner's question on this pair: of every (object pixel, hole pixel, rotation), which
    // is nearest? Picks: up to 30 object pixels spread over the object; places: every hole pixel
    // (the correspondences' kit ends); single pixels (the planner's patch_radius 0).
    {
      std::vector<int64_t> pick_rows, place_rows;
      std::set<std::pair<int, int>> holes;
      const size_t pick_stride = std::max<size_t>(1, n / 30);
      for (size_t i = 0; i < n; ++i) {
        const auto& [kit_rc, object_rc] = s->correspondences[i];
        int orow, ocol;
        if (i % pick_stride == 0 && PixelOf(ToNetworkRc(object_rc, ds), h, w, orow, ocol)) pick_rows.push_back(Flat(0, orow, ocol, h, w));
        const Eigen::Vector2d hole = ToNetworkRc(kit_rc, ds);
        holes.emplace(static_cast<int>(std::floor(hole.x())), static_cast<int>(std::floor(hole.y())));
      }
      const torch::Tensor picks = pick_rows.empty() ? torch::Tensor() : Gather(obj_rows, pick_rows);
      double best = std::numeric_limits<double>::infinity(), best_any = best;
      int best_k = -1, best_any_k = -1;
      for (int k = 0; k < R && !pick_rows.empty(); ++k) {
        const torch::Tensor window = kit_rows.slice(0, Flat(k, 0, 0, S, S), Flat(k + 1, 0, 0, S, S));
        const double d_any = torch::cdist(picks, window).min().item<double>();
        if (d_any < best_any) best_any = d_any, best_any_k = k;
        place_rows.clear();
        for (const auto& [hr, hc] : holes) {
          int kr, kc;
          if (PixelOf(RotatePoint(win.ToWindow(Eigen::Vector2d(hr + 0.5, hc + 0.5)), angles[k], S, S), S, S, kr, kc))
            place_rows.push_back(Flat(k, kr, kc, S, S));
        }
        if (place_rows.empty()) continue;
        const double d = torch::cdist(picks, Gather(kit_rows, place_rows)).min().item<double>();
        if (d < best) best = d, best_k = k;
      }
      if (best_k >= 0) {
        plan_within += CircularDistance(best_k, truth, R) <= 1;
        plan_flipped += CircularDistance(best_k, truth, R) >= R / 2 - 1;
        ++plan_pairs;
      }
      if (best_any_k >= 0) plan_any_within += CircularDistance(best_any_k, truth, R) <= 1;
    }
    // Consensus over the pair: the rotation with the lowest mean distance.
    int best_c = -1;
    double best_mean = std::numeric_limits<double>::infinity();
    for (int k = 0; k < R; ++k)
      if (counted[k] > 0 && total[k] / counted[k] < best_mean) best_mean = total[k] / counted[k], best_c = k;
    if (best_c >= 0) {
      exact_c += best_c == truth;
      within_c += CircularDistance(best_c, truth, R) <= 1;
      ++pairs;
    }
    // Nearest-descriptor match over the whole kit window at the true rotation, for 20 pixels.
    std::shuffle(error_queries.begin(), error_queries.end(), rng);
    if (error_queries.size() > 20) error_queries.resize(20);
    if (!error_queries.empty()) {
      const torch::Tensor window_rows = kit_rows.slice(0, Flat(truth, 0, 0, S, S), Flat(truth + 1, 0, 0, S, S));
      for (const auto& [qrow, true_row] : error_queries) {
        const int64_t nearest = (window_rows - obj_rows[qrow]).pow(2).sum(1).argmin().item<int64_t>();
        const int64_t t = true_row - Flat(truth, 0, 0, S, S);
        const double dr = static_cast<double>(nearest / S - t / S), dc = static_cast<double>(nearest % S - t % S);
        errors_mm.push_back(std::hypot(dr, dc) * ds * ws.pixel_size() * 1000);
      }
    }
  }
  net->train();
  const double median = Median(errors_mm);
  return {{"pairs", pairs},
          {"pixel_pairs", pixels},
          {"rotation_exact", Ratio(exact, pixels)},
          {"rotation_within_one", Ratio(within, pixels)},
          {"rotation_exact_consensus", Ratio(exact_c, pairs)},
          {"rotation_within_one_consensus", Ratio(within_c, pairs)},
          {"match_error_mm_median", std::isfinite(median) ? Json(median) : Json(nullptr)},
          {"flip_resolved", Ratio(flip_resolved, flip_pixels)},
          {"flip_resolved_consensus", Ratio(flip_resolved_c, flip_pairs)},
          {"plan_rotation_within_one", Ratio(plan_within, plan_pairs)},
          {"plan_flipped", Ratio(plan_flipped, plan_pairs)},
          {"plan_any_place_rotation_within_one", Ratio(plan_any_within, plan_pairs)}};
}

// ---------------------------------------------------------------------------------------------
// Training steps

struct StepResult {
  double loss = 0;
  int images = 0;
  bool finite = true;  ///< false: the loss or a gradient was NaN or infinite, and the step was not applied.
};

/// Gradients all-reduced in buckets of at most this size: 4 MB, about 1M parameters (the cpu
/// profile's networks fit one bucket, the paper profile's 7.3M parameters take eight).
constexpr int64_t kGradientBucketBytes = 4 << 20;

/// How one step's global batch is shared among the ranks: rank r computes slots
/// [r x batch, (r + 1) x batch) of the batch x size slots, each slot with its own random stream
/// drawn from the step's, so that the samples, augmentations and labels of a step are the same
/// whatever the number of ranks. One process: rank 0 of 1, no group.
struct StepRanks {
  RankGroup* group = nullptr;
  GradientBuckets* buckets = nullptr;
  int rank = 0, size = 1;
  /// Sums counts over the ranks, in place.
  void Sum(std::vector<double>& v) const {
    if (!group || v.empty()) return;
    torch::Tensor t = torch::tensor(v, torch::kFloat64);
    group->SumInPlace(t);
    for (size_t i = 0; i < v.size(); ++i) v[i] = t[static_cast<int64_t>(i)].item<double>();
  }
  int Max(int v) const {
    if (!group) return v;
    torch::Tensor t = torch::tensor({static_cast<int64_t>(v)}, torch::kInt64);
    group->MaxInPlace(t);
    return static_cast<int>(t.item<int64_t>());
  }
  /// This rank's slots' random streams, `per_rank` of them.
  std::vector<Rng> SlotRngs(Rng& step_rng, int per_rank) const {
    std::vector<uint64_t> seeds(static_cast<size_t>(per_rank) * size);
    for (auto& x : seeds) x = step_rng();
    std::vector<Rng> out;
    for (int b = 0; b < per_rank; ++b) out.push_back(MakeRng(seeds[static_cast<size_t>(rank) * per_rank + b]));
    return out;
  }
};

/// Backpropagates this rank's share of the loss (its sums over the global batch's counts), sums
/// the gradients over the ranks, and applies the step only when the loss and every gradient are
/// finite, so that a diverging run never writes NaN weights into the network or a checkpoint.
/// Every rank then holds the same gradients and takes the same decision.
StepResult BackwardAndStep(const torch::Tensor& loss, Fcn& net, torch::optim::Optimizer& opt, int images, const StepRanks& ranks) {
  opt.zero_grad();
  loss.backward();
  double value = loss.item<double>();
  if (ranks.group) {
    ranks.buckets->AllReduce(*ranks.group);
    value = ranks.group->Sum(value);
  }
  StepResult r{value, images, std::isfinite(value)};
  for (const auto& p : net->parameters())
    if (r.finite && p.grad().defined()) r.finite = torch::isfinite(p.grad()).all().item<bool>();
  if (r.finite) opt.step();
  return r;
}

StepResult MapStep(Fcn& net, torch::optim::Optimizer& opt, const std::vector<const MapSample*>& train, bool place, const TrainConfig& cfg,
                   const Normalisation& norm, const geometry::Workspace& ws, const torch::Device& device, Rng& rng, const StepRanks& ranks) {
  const NetworkOptions& o = cfg.network;
  std::vector<Rng> slot_rngs = ranks.SlotRngs(rng, cfg.train.batch);
  std::vector<cv::Mat> inputs;
  std::vector<MapSample> batch;
  for (int b = 0; b < cfg.train.batch; ++b) {
    const MapSample& s = DrawSample(train, cfg.train.balance_kits, slot_rngs[b]);
    batch.push_back(RandomAugment(s, ws, o.downsample, cfg.train, slot_rngs[b]));
    inputs.push_back(batch.back().input);
  }
  const int h = inputs[0].rows, w = inputs[0].cols;
  PixelLabels labels;
  for (size_t b = 0; b < batch.size(); ++b)
    MapPixelLabels(batch[b], static_cast<int64_t>(b), h, w, o.downsample, cfg.train.loss, place ? batch[b].strict : batch[b].valid, slot_rngs[b],
                   labels);
  const torch::Tensor logits = net(Prepare(InputTensor(inputs), norm, o, device));
  std::vector<double> count = {static_cast<double>(labels.index.size())};
  ranks.Sum(count);  // the mean over the global batch's labelled pixels
  return BackwardAndStep(PixelBceSum(logits, labels) / count[0], net, opt, static_cast<int>(batch.size()) * ranks.size, ranks);
}

StepResult MatchStep(Fcn& net, torch::optim::Optimizer& opt, const std::vector<const MatchSample*>& train, const TrainConfig& cfg,
                     const Normalisation& norm, const geometry::Workspace& ws, const torch::Device& device, Rng& step_rng,
                     const StepRanks& ranks) {
  const NetworkOptions& o = cfg.network;
  const LossOptions& lo = cfg.train.loss;
  const int R = o.rotations, K = std::clamp(lo.rotations_per_sample, 1, R), B = cfg.train.batch;
  std::vector<Rng> slot_rngs = ranks.SlotRngs(step_rng, B);
  std::vector<MatchSample> batch;
  std::vector<cv::Mat> objects, kits;
  std::vector<double> angles;
  std::vector<std::vector<int>> subsets;
  for (int b = 0; b < B; ++b) {
    batch.push_back(RandomAugment(DrawSample(train, cfg.train.balance_kits, slot_rngs[b]), ws, o.downsample, cfg.train, slot_rngs[b]));
    const int truth = NearestRotation(batch.back().theta, R);
    subsets.push_back(ForwardedRotations(truth, R, K, lo.neighbour_turns, slot_rngs[b]));
    objects.push_back(o.fine_input ? batch.back().object_fine : batch.back().object);
    for (int k : subsets.back()) angles.push_back(RotationAngle(k, R));
  }
  // The kit windows of the global batch share one size (the largest), each centred on its own kits.
  std::vector<KitWindow> windows;
  int S = 0;
  for (const MatchSample& m : batch) {
    windows.push_back(FindKitWindow(m.kit, cfg.train.tight_canvas));
    S = std::max(S, windows.back().size);
  }
  S = ranks.Max(S);
  for (size_t b = 0; b < batch.size(); ++b) {
    if (cfg.train.tight_canvas) {
      batch[b] = CropObjectWindow(batch[b], S, S, o.downsample);
      objects[b] = o.fine_input ? batch[b].object_fine : batch[b].object;
    }
    windows[b].size = S;
    const cv::Mat kit = KitWindowImage(batch[b].kit, o.fine_input ? batch[b].kit_fine : cv::Mat(), windows[b], o.downsample);
    for (int j = 0; j < K; ++j) kits.push_back(kit);
  }
  // One forward for both streams, padded (with table) to a common canvas: batch normalisation
  // then sees the same mix in training as its running statistics describe at evaluation. The
  // canvas is h x w network pixels (`fine` input cells each with fine inputs).
  const int fine = o.fine_input ? o.downsample : 1;
  const int h = std::max(batch[0].object.rows, S), w = std::max(batch[0].object.cols, S);
  namespace F = torch::nn::functional;
  auto pad = [&](const torch::Tensor& x) { return F::pad(x, F::PadFuncOptions({0, fine * w - x.size(3), 0, fine * h - x.size(2)})); };
  const torch::Tensor desc = net(Prepare(torch::cat({pad(InputTensor(objects)), pad(RotateImages(InputTensor(kits), angles))}), norm, o, device));
  const torch::Tensor rows = DescriptorRows(desc);
  // The step's images one by one for the placement cross-entropy: one backward node for all of
  // them (a slice of `desc` per pair would add a gradient of desc's whole size for each).
  const std::vector<torch::Tensor> images = desc.unbind(0);
  const torch::Tensor& obj_rows = rows;
  const torch::Tensor& kit_rows = rows;

  // Pixel centres (network resolution) of each pair's other emptied holes.
  std::vector<std::vector<Eigen::Vector2d>> other(B);
  for (int b = 0; b < B; ++b)
    if (!batch[b].other_holes.empty())
      for (int r = 0; r < batch[b].other_holes.rows; ++r)
        for (int c = 0; c < batch[b].other_holes.cols; ++c)
          if (batch[b].other_holes.at<uint8_t>(r, c)) other[b].emplace_back(r + 0.5, c + 0.5);
  std::vector<int64_t> ma, mb, na, nb;
  std::vector<torch::Tensor> placement;
  const int matches_per = std::max(1, lo.matches), non_per = std::max(0, lo.non_matches);
  for (int b = 0; b < B; ++b) {
    const MatchSample& s = batch[b];
    Rng& rng = slot_rngs[b];
    if (s.correspondences.empty()) continue;
    const Eigen::Vector2d hole_centre = HoleCentre(s);
    auto kit_image = [&](int slot) { return static_cast<int64_t>(B + b * K + slot); };
    auto kit_pixel = [&](const Eigen::Vector2d& kit_rc, int slot, int& r, int& c) {
      return PixelOf(RotatePoint(windows[b].ToWindow(ToNetworkRc(kit_rc, o.downsample)), RotationAngle(subsets[b][slot], R), S, S), S, S, r, c);
    };
    const int n = static_cast<int>(s.correspondences.size());
    // Matches at the true rotation (slot 0).
    for (int i = 0; i < matches_per; ++i) {
      const auto& [kit_rc, object_rc] = s.correspondences[UniformInt(rng, 0, n - 1)];
      int orr, oc, kr, kc;
      if (!PixelOf(ToNetworkRc(object_rc, o.downsample), h, w, orr, oc) || !kit_pixel(kit_rc, 0, kr, kc)) continue;
      ma.push_back(Flat(b, orr, oc, h, w));
      mb.push_back(Flat(kit_image(0), kr, kc, h, w));
    }
    // Non-matches, in three equal kinds: the true partner at a wrong rotation; another pixel of
    // the same hole (a non-partner) at the true rotation, which teaches where in the hole a pixel
    // belongs; and, half and half, a pixel of another emptied hole or any kit pixel, at any
    // forwarded rotation.
    for (int i = 0; i < non_per; ++i) {
      const auto& [kit_rc, object_rc] = s.correspondences[UniformInt(rng, 0, n - 1)];
      int orr, oc, kr, kc;
      if (!PixelOf(ToNetworkRc(object_rc, o.downsample), h, w, orr, oc)) continue;
      const int kind = i % 3;
      int slot = 0;
      if (kind == 0) {
        // The true partner at a wrong rotation: not at a neighbouring one with neighbour_turns
        // (slots 2 and 3, ForwardedRotations' order), where the placement target puts part of
        // the truth.
        if (K < 2) continue;
        slot = UniformInt(rng, 1, K - 1);
        if (lo.neighbour_turns && (slot == 2 || slot == 3)) slot = 1;
        if (!kit_pixel(kit_rc, slot, kr, kc)) continue;
      } else if (kind == 1) {
        int tr, tc;
        if (!kit_pixel(kit_rc, 0, tr, tc) || !kit_pixel(s.correspondences[UniformInt(rng, 0, n - 1)].first, 0, kr, kc)) continue;
        if (std::hypot(kr - tr, kc - tc) < kNonMatchSeparation) continue;  // too close to the true partner
      } else if (!other[b].empty() && UniformInt(rng, 0, 1) == 0) {
        // A pixel of another emptied hole (another object's place) at any forwarded rotation:
        // what tells objects of similar size apart.
        slot = UniformInt(rng, 0, K - 1);
        const Eigen::Vector2d px = other[b][UniformInt(rng, 0, static_cast<int>(other[b].size()) - 1)];
        if (!PixelOf(RotatePoint(windows[b].ToWindow(px), RotationAngle(subsets[b][slot], R), S, S), S, S, kr, kc)) continue;
      } else {
        slot = UniformInt(rng, 0, K - 1);
        int tr = -1000, tc = -1000;
        kit_pixel(kit_rc, slot, tr, tc);
        kr = UniformInt(rng, 0, S - 1);
        kc = UniformInt(rng, 0, S - 1);
        if (slot == 0 && std::hypot(kr - tr, kc - tc) < kNonMatchSeparation) continue;
      }
      na.push_back(Flat(b, orr, oc, h, w));
      nb.push_back(Flat(kit_image(slot), kr, kc, h, w));
    }
    // Flip non-matches: the partner reflected through the hole's centre, in the half-turned
    // image (slot 1 whenever it was forwarded: the subset above puts it second).
    const bool flip_forwarded = K > 1 && subsets[b][1] == (subsets[b][0] + R / 2) % R && R % 2 == 0;
    for (int i = 0; flip_forwarded && i < lo.flip_non_matches; ++i) {
      const auto& [kit_rc, object_rc] = s.correspondences[UniformInt(rng, 0, n - 1)];
      int orr, oc, kr, kc;
      if (!PixelOf(ToNetworkRc(object_rc, o.downsample), h, w, orr, oc) || !kit_pixel(2 * hole_centre - kit_rc, 1, kr, kc)) continue;
      na.push_back(Flat(b, orr, oc, h, w));
      nb.push_back(Flat(kit_image(1), kr, kc, h, w));
    }
    // The placement cross-entropy: the object around an anchor slid over every forwarded kit
    // image, the anchor's partner at the true rotation the one right cell.
    if ((lo.placement_weight > 0 || lo.mined_winners > 0) && lo.placement_anchors > 0) {
      std::vector<Eigen::Vector2i> object_px;
      std::map<std::pair<int, int>, Eigen::Vector2d> partner;  // mined winners: an object pixel's first partner (kit half, full grid)
      for (const auto& c : s.correspondences) {
        int r, cc;
        if (!PixelOf(ToNetworkRc(c.second, o.downsample), h, w, r, cc)) continue;
        object_px.emplace_back(r, cc);
        if (lo.mined_winners > 0) partner.emplace(std::make_pair(r, cc), c.first);
      }
      // The anchors first, then their scores in one convolution over the pair's kit images.
      struct Anchor {
        Eigen::Vector2i pixel;
        std::vector<PlacementTarget> targets;
      };
      std::vector<Anchor> anchors;
      std::vector<std::vector<Eigen::Vector2i>> anchor_pixels;
      for (int a = 0; a < lo.placement_anchors; ++a) {
        const auto& [kit_rc, object_rc] = s.correspondences[UniformInt(rng, 0, n - 1)];
        int orr, oc, kr, kc;
        if (!PixelOf(ToNetworkRc(object_rc, o.downsample), h, w, orr, oc) || !kit_pixel(kit_rc, 0, kr, kc)) continue;
        std::vector<Eigen::Vector2i> pixels = {Eigen::Vector2i(orr, oc)};
        pixels.insert(pixels.end(), object_px.begin(), object_px.end());
        std::vector<PlacementTarget> targets = {{CellIndex(0, Eigen::Vector2i(kr, kc), S), 1.0}};
        if (lo.neighbour_turns) {
          // The turn between bins: the neighbouring rotation on its side (slot 3 after the
          // truth, slot 2 before it) takes its share.
          const double past = TurnPastBin(s.theta, R);
          const int slot = past >= 0 ? 3 : 2;
          int nr, nc;
          if (std::abs(past) > 0 && kit_pixel(kit_rc, slot, nr, nc)) {
            targets[0].weight = 1 - std::abs(past);
            targets.push_back({CellIndex(slot, Eigen::Vector2i(nr, nc), S), std::abs(past)});
          }
        }
        anchors.push_back({Eigen::Vector2i(orr, oc), std::move(targets)});
        anchor_pixels.push_back(std::move(pixels));
      }
      if (anchors.empty()) continue;
      std::vector<torch::Tensor> pair_kits;  // the windows, without the canvas's padding beyond them
      for (int j = 0; j < K; ++j) pair_kits.push_back(images[static_cast<size_t>(kit_image(j))].slice(1, 0, S).slice(2, 0, S));
      const std::vector<PlacementScores> all_scores =
          PlacementScoresOf(images[static_cast<size_t>(b)], anchor_pixels, torch::stack(pair_kits), lo.placement_radius, lo.placement_stride);
      for (size_t a = 0; a < anchors.size(); ++a) {
        const PlacementScores& scores = all_scores[a];
        const std::vector<PlacementTarget>& targets = anchors[a].targets;
        const int orr = anchors[a].pixel.x(), oc = anchors[a].pixel.y();
        if (lo.placement_weight > 0) placement.push_back(PlacementCrossEntropy(scores, targets, lo.placement_temperature));
        // Mined non-matches: the object's patch against the kit pixels under it where the
        // planner's score would place it wrongly (the best cells away from the truth), each pair
        // kept only if that kit pixel is no near-partner of its object pixel.
        for (const int64_t cell : WrongWinners(scores, targets, kNonMatchSeparation, lo.mined_winners)) {
          const PlacementCell winner = CellAt(cell, S);
          const int slot = static_cast<int>(winner.image);
          for (const Eigen::Vector2i& off : scores.offsets) {
            const Eigen::Vector2i op = Eigen::Vector2i(orr, oc) + off, kp = winner.pixel + off;
            int tr, tc;
            if (kp.x() < 0 || kp.x() >= S || kp.y() < 0 || kp.y() >= S) continue;
            const auto found = partner.find({op.x(), op.y()});
            if (found != partner.end() && kit_pixel(found->second, slot, tr, tc) && std::hypot(kp.x() - tr, kp.y() - tc) < kNonMatchSeparation)
              continue;
            na.push_back(Flat(b, op.x(), op.y(), h, w));
            nb.push_back(Flat(kit_image(slot), kp.x(), kp.y(), h, w));
          }
        }
      }
    }
  }
  const torch::Tensor empty = torch::zeros({0, obj_rows.size(1)}, obj_rows.options());
  auto take = [&](const torch::Tensor& rows, const std::vector<int64_t>& idx) { return idx.empty() ? empty : Gather(rows, idx); };
  const ContrastiveSums sums = ContrastiveSumsOf(take(obj_rows, ma), take(kit_rows, mb), take(obj_rows, na), take(kit_rows, nb), lo);
  // The means are over the global batch: each rank divides its sums by the counts of all ranks.
  std::vector<double> counts = {static_cast<double>(sums.matches), static_cast<double>(sums.non_matches),
                                static_cast<double>(placement.size())};
  ranks.Sum(counts);
  torch::Tensor total = ContrastiveFromSums(sums, static_cast<int64_t>(counts[0]), static_cast<int64_t>(counts[1]), lo).total;
  if (!placement.empty()) total = total + lo.placement_weight * torch::stack(placement).sum() / counts[2];
  return BackwardAndStep(total, net, opt, B * (K + 1) * ranks.size, ranks);
}

// ---------------------------------------------------------------------------------------------
// Checkpoints

fs::path CheckpointDir(const fs::path& out) { return out / "checkpoint"; }

void WriteCsvLog(const fs::path& out, const std::vector<LogRow>& log) {
  std::ostringstream csv;
  csv << "net,step,train_loss,seconds";
  for (const auto& m : kMetricColumns) csv << "," << m;
  csv << "\n";
  for (const LogRow& row : log) {
    csv << row.net << "," << row.step << "," << fmt::format("{:.8g}", row.train_loss) << "," << fmt::format("{:.1f}", row.seconds);
    for (const auto& m : kMetricColumns) {
      csv << ",";
      if (row.valid.contains(m) && row.valid[m].is_number()) csv << fmt::format("{:.6g}", row.valid[m].get<double>());
    }
    csv << "\n";
  }
  WriteFileAtomic(out / "train_log.csv", csv.str());
}

Json DataSummary(const TrainingSet& set) {
  Json data = Json::array();
  for (size_t i = 0; i < set.sources.size(); ++i) {
    int train = 0, valid = 0;
    for (const auto& m : set.matching)
      if (m.source == static_cast<int>(i)) (m.split == data::Split::kTrain ? train : valid) += m.split != data::Split::kTest;
    data.push_back({{"dir", set.sources[i]}, {"kit", set.kits[i]}, {"train_steps", train}, {"valid_steps", valid}});
  }
  return data;
}

/// The samples of one run: the training split, and the validation split capped and turned and
/// shifted once each as at test time (the kit is affixed during collection, so unaugmented
/// held-out pairs would not show whether rotation is learned).
struct RunSamples {
  std::vector<const MapSample*> suction_train, suction_valid, place_train, place_valid;
  std::vector<const MatchSample*> match_train, match_valid;
  std::vector<MapSample> suction_aug, place_aug;  // own the augmented validation samples
  std::vector<MatchSample> match_aug;
};

std::unique_ptr<RunSamples> SplitSamples(const TrainingSet& set, const TrainConfig& cfg, const geometry::Workspace& ws) {
  auto out = std::make_unique<RunSamples>();
  RunSamples& r = *out;
  for (const auto& s : set.suction) (s.split == data::Split::kTrain ? r.suction_train : r.suction_valid).push_back(&s);
  for (const auto& s : set.place) (s.split == data::Split::kTrain ? r.place_train : r.place_valid).push_back(&s);
  for (const auto& s : set.matching) (s.split == data::Split::kTrain ? r.match_train : r.match_valid).push_back(&s);
  auto cap = [&](auto& v) {
    v.erase(std::remove_if(v.begin(), v.end(), [](const auto* s) { return s->split != data::Split::kValid; }), v.end());
    v = Spread(v, cfg.train.valid_samples);
  };
  cap(r.suction_valid);
  cap(r.place_valid);
  cap(r.match_valid);
  // One fixed random augmentation per held-out sample.
  auto augment_all = [&](const auto& from, auto& store, auto& to) {
    store.reserve(from.size());
    for (size_t i = 0; i < from.size(); ++i) {
      Rng rng = MakeRng(cfg.train.seed ^ 0x5eedULL, 7000000ULL + i);
      store.push_back(RandomAugment(*from[i], ws, cfg.network.downsample, cfg.train, rng));
    }
    to.clear();
    for (const auto& x : store) to.push_back(&x);
  };
  augment_all(std::vector<const MapSample*>(r.suction_valid), r.suction_aug, r.suction_valid);
  augment_all(std::vector<const MapSample*>(r.place_valid), r.place_aug, r.place_valid);
  augment_all(std::vector<const MatchSample*>(r.match_valid), r.match_aug, r.match_valid);
  if (r.suction_train.empty() || r.match_train.empty()) throw InputError("--data: no training-split steps (sequence ids with id % 10 < 8)");
  return out;
}

/// The training options a checkpoint records and a resume must repeat: the options, and the world
/// size of a data-parallel run (its global batch is batch x world size).
Json CheckpointTrainJson(const TrainConfig& cfg) {
  Json j = ToJson(cfg.train);
  if (cfg.ranks.distributed()) {
    j["world_size"] = cfg.ranks.world_size;
    j["batch_norm"] = cfg.sync_batch_norm ? "sync" : "local";
  }
  return j;
}

/// The state a fresh run starts from; --init lends its normalisation and must match the options
/// and the data's grid.
CheckpointState FreshState(const TrainConfig& cfg, const TrainingSet& set, const std::vector<std::string>& data_dirs) {
  const NetworkOptions& o = cfg.network;
  CheckpointState state;
  state.network = ToJson(o);
  state.train = CheckpointTrainJson(cfg);
  state.data = data_dirs;
  state.init = cfg.init.string();
  state.normalisation = ToJson(ComputeNormalisation(set));
  if (!cfg.init.empty()) {
    const ModelInfo init = ReadModelInfo(cfg.init);
    std::string why;
    if (!CanGrow(init.network, o, &why)) throw InputError(fmt::format("--init {}: {}", cfg.init.string(), why));
    if (!geometry::SameGrid(init.workspace, set.workspace))
      throw InputError(fmt::format("--init {}: it was trained on {}, the data has {}", cfg.init.string(), geometry::DescribeGrid(init.workspace),
                                   geometry::DescribeGrid(set.workspace)));
    state.normalisation = ToJson(init.normalisation);
  }
  return state;
}

/// Where one run writes: the model folder, its checkpoint folder and state.json.
struct RunFiles {
  fs::path out, checkpoint_dir, state_path;
  explicit RunFiles(const fs::path& model_dir)
      : out(model_dir), checkpoint_dir(CheckpointDir(model_dir)), state_path(CheckpointDir(model_dir) / "state.json") {}
  void WriteState(const CheckpointState& state) const { WriteJsonFile(state_path, state.ToJson()); }
  /// Removes the checkpoint files `before` named that `now` no longer does.
  void RemoveStale(const CheckpointState& before, const CheckpointState& now) const {
    std::error_code rm;
    for (const auto& old : {before.weights, before.optimizer})
      if (old && old != now.weights && old != now.optimizer) fs::remove(checkpoint_dir / *old, rm);
  }
};

/// Everything one network's training needs besides its name.
struct RunContext {
  const TrainConfig& cfg;
  const RunSamples& samples;
  const Normalisation& norm;
  const geometry::Workspace& ws;
  const torch::Device& device;
  const RunFiles& files;
  int* steps_this_run;  // optimiser steps of this process (the abort test hook)
  RankGroup* group;     // the other ranks of a data-parallel run, or null
  /// Whether this process writes the model directory (rank 0).
  bool writer() const { return !group || group->rank() == 0; }
};

/// Trains (or continues) network `name` and records it in `state` as finished.
void TrainNetwork(const std::string& name, const RunContext& run, CheckpointState& state) {
  const TrainConfig& cfg = run.cfg;
  const NetworkOptions& o = cfg.network;
  const RunSamples& samples = run.samples;
  const int net_index = NetIndex(name);
  std::error_code ec;
  torch::manual_seed(cfg.train.seed * 31 + net_index);
  Fcn net = MakeNetwork(name, o);
  net->to(run.device);
  ApplyMemoryFormat(net);
  if (!cfg.init.empty() && fs::exists(cfg.init / (name + ".pt"), ec)) {
    GrowFrom(net, o, cfg.init / (name + ".pt"), ReadModelInfo(cfg.init).network);
    net->to(run.device);
    ApplyMemoryFormat(net);
  }
  torch::optim::Adam opt(net->parameters(), torch::optim::AdamOptions(cfg.train.learning_rate).weight_decay(cfg.train.weight_decay));
  int start = 0;
  double seconds_before = 0;
  if (state.current == name) {
    start = state.step;
    seconds_before = state.seconds;
    LoadNetwork(net, run.files.checkpoint_dir / *state.weights);
    const fs::path opt_path = run.files.checkpoint_dir / *state.optimizer;
    std::istringstream archive(ReadTorchArchive(opt_path, "the optimiser state"));
    try {
      torch::load(opt, archive);
    } catch (const std::exception& e) {  // c10::Error, TorchScript's errors
      throw InputError(fmt::format("{}: cannot read the optimiser state: {}", opt_path.string(), TorchErrorLine(e)));
    }
  }
  // Data-parallel: every rank starts where rank 0 does (the same network, step and weights) and
  // normalises with the global batch's statistics.
  std::unique_ptr<GradientBuckets> buckets;
  StepRanks ranks;
  double step_seconds = 0, step_collective_seconds = 0;  // in optimiser steps only (no validation, no checkpoints)
  if (run.group) {
    const int where = net_index * 100000000 + start;
    if (StepRanks{run.group}.Max(where) != -StepRanks{run.group}.Max(-where))
      throw InputError(fmt::format("{}: rank {} would start {} at step {}, another rank elsewhere: every rank must see the same --out folder "
                                   "(a shared file system) and its checkpoint",
                                   cfg.out.string(), run.group->rank(), name, start));
    BroadcastModule(*net, *run.group);
    if (cfg.sync_batch_norm) SynchroniseBatchNorm(net, run.group);
    buckets = std::make_unique<GradientBuckets>(net->parameters(), kGradientBucketBytes);
    ranks = {run.group, buckets.get(), run.group->rank(), run.group->size()};
  }
  const int steps = name == "matching" && cfg.train.matching_steps > 0 ? cfg.train.matching_steps : cfg.train.steps;
  const int valid_every = cfg.train.valid_every > 0 ? cfg.train.valid_every : std::max(1, steps / 10);
  const auto net_start = Clock::now();
  auto elapsed = [&] { return seconds_before + Seconds(net_start); };
  auto validate = [&]() -> Json {
    if (name == "matching") return ValidateMatching(net, samples.match_valid, run.norm, o, run.ws, run.device, cfg.train.seed);
    return ValidateMaps(net, name == "place" ? samples.place_valid : samples.suction_valid, name == "place", run.norm, o, run.device);
  };
  auto checkpoint = [&](int done) {
    const std::string weights = fmt::format("{}_step{:06d}.pt", name, done), optim = fmt::format("{}_step{:06d}_optimizer.pt", name, done);
    const CheckpointState before = state;
    if (!run.writer()) {  // the other ranks keep the same state in memory, and write nothing
      state.current = name;
      state.step = done;
      state.weights = weights;
      state.optimizer = optim;
      state.seconds = elapsed();
      return;
    }
    try {
      SaveNetwork(net, run.files.checkpoint_dir / weights);
      SaveOptimizer(opt, run.files.checkpoint_dir / optim);
      state.current = name;
      state.step = done;
      state.weights = weights;
      state.optimizer = optim;
      state.seconds = elapsed();
      run.files.WriteState(state);  // the checkpoint exists once this file names it
    } catch (const WriteError&) {  // a full disk: the previous checkpoint stands, nothing new is left
      state = before;
      std::error_code rm;
      fs::remove(run.files.checkpoint_dir / weights, rm);
      fs::remove(run.files.checkpoint_dir / optim, rm);
      throw;
    }
    run.files.RemoveStale(before, state);
  };
  auto log_row = [&](int done, double loss) {
    Json valid = validate();
    state.log.push_back({name, done, loss, elapsed(), valid});
    if (run.writer()) WriteCsvLog(cfg.out, state.log);
    return valid;
  };

  Progress bar(fmt::format("{} steps", name), steps, cfg.progress, start);
  double loss_sum = 0;
  int loss_n = 0, images = 0, final_steps = steps;
  Json last_valid;
  int saved = start;  // the step of this network's last checkpoint
  for (int step = start; step < steps; ++step) {
    if (cfg.abort_after_steps >= 0 && *run.steps_this_run >= cfg.abort_after_steps) throw TrainingAborted("training aborted (test hook)");
    bool cancel = cfg.cancelled && cfg.cancelled();
    if (run.group && cfg.cancelled) cancel = run.group->Sum(cancel) > 0;  // all ranks stop together
    if (cancel) throw Cancelled("training cancelled; rerun with resume to continue from the last checkpoint");
    Rng rng = MakeRng(cfg.train.seed, static_cast<uint64_t>(net_index) * 100000000ULL + static_cast<uint64_t>(step));
    for (auto& group : opt.param_groups()) static_cast<torch::optim::AdamOptions&>(group.options()).lr(LearningRateAt(cfg.train, step, steps));
    const auto step_start = Clock::now();
    const double collective_before = run.group ? run.group->seconds() : 0;
    const StepResult r = name == "matching" ? MatchStep(net, opt, samples.match_train, cfg, run.norm, run.ws, run.device, rng, ranks)
                                            : MapStep(net, opt, name == "place" ? samples.place_train : samples.suction_train, name == "place",
                                                      cfg, run.norm, run.ws, run.device, rng, ranks);
    step_seconds += Seconds(step_start);
    if (run.group) step_collective_seconds += run.group->seconds() - collective_before;
    if (!r.finite)
      throw InputError(fmt::format("{}: training stopped at {} step {}: the loss or a gradient is not finite (loss {}), the step was not applied; "
                                   "{}; lower --learning-rate and train again",
                                   cfg.out.string(), name, step + 1, r.loss,
                                   saved > 0 ? fmt::format("the checkpoint of step {} is kept", saved) : std::string("no checkpoint of it was written")));
    ++*run.steps_this_run;
    loss_sum += r.loss;
    ++loss_n;
    images += r.images;
    const int done = step + 1;
    const double rate = images / std::max(1e-9, step_seconds);
    bar.Update(done, fmt::format("loss {:.4f}  {:.1f} img/s", r.loss, rate));
    if (cfg.on_step) cfg.on_step(name, done, steps, r.loss);
    if (done % valid_every == 0 || done == steps) {
      last_valid = log_row(done, loss_sum / loss_n);
      loss_sum = 0;
      loss_n = 0;
    }
    if (done % cfg.train.checkpoint_every == 0 && done != steps) {
      bool stop = cfg.stop_early && cfg.stop_early(name, done);
      if (run.group && cfg.stop_early) stop = run.group->Sum(stop) > 0;  // a budget ends every rank at the same step
      if (stop) {
        final_steps = done;
        if (done % valid_every != 0) last_valid = log_row(done, loss_sum / std::max(1, loss_n));
        break;
      }
      checkpoint(done);
      saved = done;
    }
  }
  bar.Finish();
  if (last_valid.is_null()) last_valid = validate();
  if (run.writer()) SaveNetwork(net, cfg.out / (name + ".pt"));
  const double secs = elapsed();
  state.finished[name] = {{"steps", final_steps}, {"seconds", secs}, {"images_per_s", images / std::max(1e-9, step_seconds)},
                          {"parameters", ParameterCount(*net)}, {"valid", last_valid}};
  if (final_steps != steps) state.finished[name]["stopped_early"] = true;
  if (run.group) {
    // Rank 0's time in collectives (gradients, batch statistics, counts, waiting for the slower
    // rank included) and its share of the optimiser steps' time, in this run.
    state.finished[name]["collective_seconds"] = step_collective_seconds;
    state.finished[name]["collective_share"] = step_collective_seconds / std::max(1e-9, step_seconds);
  }
  const CheckpointState before = state;
  state.current.reset();
  state.step = 0;
  state.seconds = 0.0;
  state.weights.reset();
  state.optimizer.reset();
  if (run.writer()) {
    run.files.WriteState(state);
    run.files.RemoveStale(before, state);
  }
  if (cfg.progress) {
    std::string metrics;
    for (const auto& [k, v] : last_valid.items())
      if (v.is_number_float()) metrics += fmt::format(" {} {:.3f}", k, v.get<double>());
    fmt::print(stderr, "train: {} done in {:.0f} s; validation:{}\n", name, secs, metrics.empty() ? " none (no validation split)" : metrics);
  }
}

/// Fine-tuning some networks: the others come along unchanged from --init (same normalisation),
/// so the result is a whole model. `write`: copy their weights into the model directory (rank 0);
/// else only record them.
void CarryOverFromInit(const TrainConfig& cfg, CheckpointState& state, bool write) {
  if (cfg.init.empty()) return;
  const ModelInfo init = ReadModelInfo(cfg.init);
  const Json per_net = init.json.contains("training") ? init.json["training"].value("per_net", Json::object()) : Json::object();
  for (const std::string& name : init.nets) {
    if (state.finished.contains(name)) continue;
    if (write && ToJson(init.network) == ToJson(cfg.network)) {
      const fs::path tmp = cfg.out / (name + ".pt.tmp");
      fs::copy_file(cfg.init / (name + ".pt"), tmp, fs::copy_options::overwrite_existing);
      fs::rename(tmp, cfg.out / (name + ".pt"));
    } else if (write) {  // grown (skip connections added, at zero): the same function in the new network's weights
      Fcn net = MakeNetwork(name, cfg.network);
      GrowFrom(net, cfg.network, cfg.init / (name + ".pt"), init.network);
      SaveNetwork(net, cfg.out / (name + ".pt"));
    }
    Json entry = per_net.is_object() && per_net.contains(name) ? per_net[name] : Json::object();
    entry["from_init"] = cfg.init.string();
    entry["seconds"] = 0.0;  // no training time in this run
    state.finished[name] = entry;
  }
}

/// model.json of a finished run.
Json ModelJson(const TrainConfig& cfg, const TrainingSet& set, const CheckpointState& state, const std::string& commit) {
  double total_seconds = 0;
  std::vector<std::string> nets;
  for (const std::string& name : kNetOrder)
    if (state.finished.contains(name)) {
      nets.push_back(name);
      total_seconds += state.finished[name]["seconds"].get<double>();
    }
  return {{"format", "form2fit-model"},
          {"version", kModelVersion},
          {"network", ToJson(cfg.network)},
          {"workspace", geometry::ToJson(set.workspace)},
          {"normalisation", state.normalisation},
          {"nets", nets},
          {"training",
           {{"data", DataSummary(set)},
            {"init", cfg.init.empty() ? Json(nullptr) : Json(cfg.init.string())},
            {"options", ToJson(cfg.train)},
            {"per_net", state.finished},
            {"seconds", total_seconds},
            {"threads", torch::get_num_threads()},
            {"device", cfg.train.device},
            {"world_size", cfg.ranks.world_size},
            {"global_batch", cfg.train.batch * cfg.ranks.world_size},
            {"batch_norm", cfg.sync_batch_norm || !cfg.ranks.distributed() ? "sync" : "local"},
            {"commit", commit}}}};
}

}  // namespace

std::vector<int> ForwardedRotations(int truth, int rotations, int count, bool neighbours, Rng& rng) {
  const int R = rotations, K = std::clamp(count, 1, R);
  std::vector<int> subset = {truth};
  auto add = [&](int k) {
    if (static_cast<int>(subset.size()) < K && std::find(subset.begin(), subset.end(), k) == subset.end()) subset.push_back(k);
  };
  // The true rotation, the opposite one (a 180-degree flip, the commonest mistake on
  // near-symmetric outlines), the neighbouring bins (the planner's one-bin misses) and random
  // others.
  add((truth + R / 2) % R);
  if (neighbours) {
    add((truth + R - 1) % R);
    add((truth + 1) % R);
  }
  std::vector<int> others;
  for (int k = 0; k < R; ++k)
    if (std::find(subset.begin(), subset.end(), k) == subset.end()) others.push_back(k);
  std::shuffle(others.begin(), others.end(), rng);
  subset.insert(subset.end(), others.begin(), others.begin() + (K - static_cast<int>(subset.size())));
  return subset;
}

TrainResult TrainResult::FromModelJson(const Json& model, const std::string& where) {
  const JsonField root(model, where, "");
  const JsonField training = root.At("training");
  const JsonField per_net = training.At("per_net");
  per_net.ExpectObject();
  TrainResult out;
  out.model = model;
  out.seconds = training.At("seconds").Number();
  for (const auto& [name, m] : per_net.json().items()) {
    NetTraining n;
    n.net = name;
    n.steps = m.value("steps", 0);
    n.seconds = m.value("seconds", 0.0);
    n.images_per_s = m.value("images_per_s", 0.0);
    n.valid = m.value("valid", Json::object());
    n.stopped_early = m.value("stopped_early", false);
    n.from_init = m.value("from_init", std::string());
    out.nets.push_back(std::move(n));
  }
  return out;
}

TrainResult Train(const TrainConfig& cfg) {
  const std::string commit = BuildCommit();  // the source this run started from
  const torch::Device device = DeviceOf(cfg.train.device);
  SetThreads(cfg.train.threads);
  if (cfg.train.nets.empty()) throw InputError("--nets: no network to train");
  for (const auto& n : cfg.train.nets) NetIndex(n);
  if (cfg.train.steps < 1) throw InputError("--steps: must be at least 1");
  if (cfg.train.matching_steps < 0) throw InputError(fmt::format("--matching-steps: must be >= 0, got {}", cfg.train.matching_steps));
  if (cfg.train.batch < 1) throw InputError("--batch: must be at least 1");
  if (cfg.network.fine_input && (cfg.network.downsample < 2 || cfg.network.downsample % 2 != 0))
    throw InputError(fmt::format("--fine-input: needs a network pixel of an even number of heightmap cells (the cpu profile), not {}",
                                 cfg.network.downsample));
  LearningRateAt(cfg.train, 0, cfg.train.steps);  // an unknown schedule fails here, before any work
  if (cfg.train.loss.mined_winners < 0 || cfg.train.loss.mined_winners > kMaxMinedWinners)
    throw InputError(fmt::format("--mined-winners: must be 0 to {}, got {}", kMaxMinedWinners, cfg.train.loss.mined_winners));
  if (cfg.train.loss.mined_winners > 0 && cfg.train.loss.placement_anchors < 1)
    throw InputError("--mined-winners: mines at the placement anchors; needs --placement-anchors of at least 1");
  if (cfg.train.loss.neighbour_turns && cfg.train.loss.rotations_per_sample < 4)
    throw InputError(fmt::format(
        "--neighbour-turns: needs --rotations-per-pair of at least 4 (the truth, its half turn and both neighbours), got {} "
        "(or --no-neighbour-turns)",
        cfg.train.loss.rotations_per_sample));

  if (cfg.rank_timeout_s <= 0) throw InputError(fmt::format("--rank-timeout: must be > 0 seconds, got {}", cfg.rank_timeout_s));
  // The other ranks first (a bounded rendezvous), so that every rank checks --out before rank 0
  // writes into it.
  std::unique_ptr<RankGroup> group;
  if (cfg.ranks.distributed())
    group = std::make_unique<RankGroup>(cfg.ranks, std::chrono::milliseconds(static_cast<int64_t>(cfg.rank_timeout_s * 1000)));
  const bool writer = !group || group->rank() == 0;
  const RunFiles files(cfg.out);
  std::error_code ec;
  if (!cfg.resume && (fs::exists(cfg.out / "model.json", ec) || fs::exists(files.state_path, ec)))
    throw InputError(fmt::format("{}: already holds a model or a checkpoint; use --resume or another --out", cfg.out.string()));
  if (cfg.resume && fs::exists(files.state_path, ec)) {
    const Json saved = ReadJsonFile(files.state_path);
    const int saved_world = saved.contains("train") && saved["train"].is_object() ? saved["train"].value("world_size", 1) : 1;
    if (saved_world != cfg.ranks.world_size)
      throw InputError(fmt::format("{}: train.world_size: the checkpoint was written by a run of {} rank(s), this one has {}; resume with "
                                   "as many ranks (the global batch is --batch x ranks)",
                                   files.state_path.string(), saved_world, cfg.ranks.world_size));
  }
  if (group) group->Barrier();
  if (writer) {
    fs::create_directories(files.checkpoint_dir, ec);
    if (ec) throw InputError(fmt::format("{}: cannot create directory: {}", cfg.out.string(), ec.message()));
  }

  const bool fine_matching =
      cfg.network.fine_input && std::find(cfg.train.nets.begin(), cfg.train.nets.end(), "matching") != cfg.train.nets.end();
  const TrainingSet set = LoadTrainingSet(cfg.data, cfg.network.downsample, 2000, cfg.progress, fine_matching);
  const geometry::Workspace ws(set.workspace);
  std::vector<std::string> data_dirs;
  for (const auto& d : cfg.data) data_dirs.push_back(d.string());
  CheckpointState state = cfg.resume && fs::exists(files.state_path, ec)
                              ? CheckpointState::Resume(files.state_path, ToJson(cfg.network), CheckpointTrainJson(cfg), data_dirs)
                              : FreshState(cfg, set, data_dirs);
  const Normalisation norm = NormalisationFromJson(JsonField(state.normalisation, files.state_path.string(), "normalisation"));
  const std::unique_ptr<RunSamples> samples = SplitSamples(set, cfg, ws);

  int steps_this_run = 0;
  const RunContext run{cfg, *samples, norm, ws, device, files, &steps_this_run, group.get()};
  Json model;
  try {
    for (const std::string& name : kNetOrder) {
      if (std::find(cfg.train.nets.begin(), cfg.train.nets.end(), name) == cfg.train.nets.end()) continue;
      if (state.finished.contains(name)) continue;
      TrainNetwork(name, run, state);
    }
    CarryOverFromInit(cfg, state, writer);
    model = ModelJson(cfg, set, state, commit);
    if (writer) {
      WriteCsvLog(cfg.out, state.log);
      WriteJsonFile(cfg.out / "model.json", model);  // last: the model is complete once this exists
    }
  } catch (const WriteError& e) {
    throw WriteError(fmt::format("{}; training stopped, its last checkpoint kept ({}): free space and rerun with --resume", e.what(),
                                 state.current ? fmt::format("{} step {}", *state.current, state.step)
                                               : fmt::format("{} network(s) finished", state.finished.size())));
  }
  if (writer) fs::remove_all(files.checkpoint_dir, ec);
  return TrainResult::FromModelJson(model, (cfg.out / "model.json").string());
}

Json EvaluateModel(const fs::path& model_dir, const std::vector<fs::path>& data, const std::string& split_name, int max_samples) {
  const ModelInfo info = ReadModelInfo(model_dir);
  const NetworkOptions& o = info.network;
  data::Split split;
  if (split_name == "valid") split = data::Split::kValid;
  else if (split_name == "test") split = data::Split::kTest;
  else if (split_name == "train") split = data::Split::kTrain;
  else throw InputError(fmt::format("--split: unknown split \"{}\" (train, valid or test)", split_name));
  const TrainingSet set = LoadTrainingSet(data, o.downsample, 2000, false, o.fine_input);
  if (!geometry::SameGrid(info.workspace, set.workspace))
    throw InputError(fmt::format("{}/manifest.json: workspace: {} differs from the model's {} ({})", data.front().string(),
                                 geometry::DescribeGrid(set.workspace), geometry::DescribeGrid(info.workspace), model_dir.string()));
  const geometry::Workspace ws(set.workspace);
  auto pick = [&](const auto& all) {
    std::vector<const std::remove_reference_t<decltype(all[0])>*> v;
    for (const auto& s : all)
      if (s.split == split) v.push_back(&s);
    return Spread(v, max_samples);
  };
  Json out = {{"model", model_dir.string()}, {"split", split_name}, {"commit", BuildCommit()}};
  const torch::Device device = torch::kCPU;
  for (const std::string& name : info.nets) {
    Fcn net = MakeNetwork(name, o);
    LoadNetwork(net, model_dir / (name + ".pt"));
    if (name == "matching") out[name] = ValidateMatching(net, pick(set.matching), info.normalisation, o, ws, device, 1);
    else out[name] = ValidateMaps(net, pick(name == "place" ? set.place : set.suction), name == "place", info.normalisation, o, device);
  }
  return out;
}

}  // namespace form2fit::nn
