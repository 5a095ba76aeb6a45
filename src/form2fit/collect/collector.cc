#include "form2fit/collect/collector.h"

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <mutex>
#include <thread>

#include <fmt/format.h>
#include <opencv2/imgproc.hpp>

#include "form2fit/common/error.h"
#include "form2fit/data/dataset_writer.h"
#include "form2fit/perception/heightmap.h"
#include "form2fit/perception/heightmap_cues.h"
#include "form2fit/sim/ground_truth.h"
#include "form2fit/sim/policies.h"
#include "form2fit/sim/scene.h"
#include "form2fit/sim/success_judge.h"
#include "form2fit/sim/suction_tool.h"

namespace form2fit::collect {
namespace {

namespace g = geometry;
/// Cells around a failed attempt that exploration avoids for the rest of the step.
constexpr int kFailedRadius = 3;
/// Tries for a free place spot before shrinking the clearance disc.
constexpr int kPlaceTries = 300;

/// An exploration suction point (full-grid cell) from heightmap cues only, or nullopt.
std::optional<Eigen::Vector2i> ExplorePoint(const perception::Heightmap& hm, const g::Workspace& ws,
                                            const std::vector<Eigen::Vector2d>& failed, const CollectorOptions& opt, Rng& rng) {
  const perception::Heightmap kit_half = perception::KitHalf(hm, ws);
  const cv::Mat& kit = kit_half.height;
  const double plate = perception::KitTopHeight(kit_half);
  const cv::Mat flat = perception::FlatCells(kit, opt.flat_radius, ws.pixel_size(), opt.flatness);
  std::vector<Eigen::Vector2i> candidates;
  for (int r = 0; r < kit.rows; ++r)
    for (int c = 0; c < kit.cols; ++c) {
      const float h = kit.at<float>(r, c);
      if (h <= opt.min_object_height || std::fabs(h - plate) <= opt.plate_tolerance) continue;
      if (!flat.at<uint8_t>(r, c)) continue;
      bool near_failure = false;
      for (const auto& f : failed) near_failure |= (f - Eigen::Vector2d(r + 0.5, c + 0.5)).cwiseAbs().maxCoeff() <= kFailedRadius;
      if (!near_failure) candidates.emplace_back(r, c);
    }
  if (candidates.empty()) return std::nullopt;
  return candidates[UniformInt(rng, 0, int(candidates.size()) - 1)];
}

/// The suction network's choice (full-grid cell): the highest logit on the kit half at least
/// kFailedRadius cells from this step's failed attempts, or nullopt if none is left.
std::optional<Eigen::Vector2i> ModelPoint(const perception::Heightmap& hm, const g::Workspace& ws, const std::vector<Eigen::Vector2d>& failed,
                                          const nn::Model& model) {
  const cv::Mat logits = model.SuctionLogits(perception::KitHalf(hm, ws));
  const int ds = model.info().network.downsample;
  float best = -std::numeric_limits<float>::infinity();
  std::optional<Eigen::Vector2i> out;
  for (int r = 0; r < logits.rows; ++r)
    for (int c = 0; c < logits.cols; ++c) {
      const float v = logits.at<float>(r, c);
      if (v <= best) continue;
      const Eigen::Vector2i cell(r * ds + ds / 2, c * ds + ds / 2);
      bool near_failure = false;
      for (const auto& f : failed) near_failure |= (f - Eigen::Vector2d(cell.x() + 0.5, cell.y() + 0.5)).cwiseAbs().maxCoeff() <= kFailedRadius;
      if (near_failure) continue;
      best = v;
      out = cell;
    }
  return out;
}

/// A free place point (full-grid cell) in the object half: no seen object within `radius` metres.
Eigen::Vector2i SamplePlace(const perception::Heightmap& hm, const g::Workspace& ws, double radius, double min_height, Rng& rng) {
  const int half = ws.half_cols();
  for (double rad = radius;; rad *= 0.8) {
    const int rc = int(std::ceil(rad / ws.pixel_size()));
    if (2 * rc >= ws.cols() - half || 2 * rc >= ws.rows()) continue;
    for (int t = 0; t < kPlaceTries; ++t) {
      const int r = UniformInt(rng, rc, ws.rows() - 1 - rc), c = UniformInt(rng, half + rc, ws.cols() - 1 - rc);
      bool free = true;
      for (int dr = -rc; dr <= rc && free; ++dr)
        for (int dc = -rc; dc <= rc && free; ++dc)
          if (dr * dr + dc * dc <= rc * rc && hm.height.at<float>(r + dr, c + dc) > min_height) free = false;
      if (free) return {r, c};
    }
    if (rc <= 2) return {UniformInt(rng, 2, ws.rows() - 3), UniformInt(rng, half + 2, ws.cols() - 3)};
  }
}

/// The centre of cell `rc` at its height.
Eigen::Vector3d CellPoint(const perception::Heightmap& hm, const g::Workspace& ws, const Eigen::Vector2i& rc) {
  return perception::SurfacePoint(hm, ws, rc.cast<double>() + Eigen::Vector2d(0.5, 0.5));
}

Json PosesJson(const sim::World& world) {
  Json j = Json::array();
  for (int i = 0; i < world.num_objects(); ++i) {
    const g::RigidTransform X = world.ObjectPose(i);
    j.push_back({{"object", i},
                 {"name", world.object_type(i).name},
                 {"position_mm", {X.translation().x() * 1e3, X.translation().y() * 1e3, X.translation().z() * 1e3}},
                 {"yaw_deg", g::YawOf(X) * 180 / M_PI}});
  }
  return j;
}

struct Shared {
  std::mutex mutex;
  data::DatasetWriter* writer = nullptr;
  CollectionStats total;
  int done = 0;
  int owned = 0;    // sequences this run's shard holds (all of them unsharded)
  int written = 0;  // steps written in this run
  std::filesystem::path out;
};

/// One sequence's cell: the kit affixed at its collection pose with its objects seated, the
/// camera (seeded per sequence) and the suction tool.
struct SequenceCell {
  sim::World world;
  sim::SimCamera camera;
  sim::SuctionTool tool;
  SequenceCell(const kits::KitModel& kit, const g::Workspace& ws, const CollectorOptions& opt, int s, Rng& rng)
      : world(sim::SampleScene({kit}, ws, CollectionScene(), rng)), camera(world, opt.camera, opt.seed * 7919 + uint64_t(s)), tool(world) {
    world.Settle();
  }
  static sim::SceneOptions CollectionScene() {
    sim::SceneOptions o;
    o.random_kit_pose = false;
    o.objects_seated = true;
    o.train_slots_only = true;
    return o;
  }
};

/// What the rewind needs of a disassembly step.
struct DoneStep {
  Eigen::Vector3d p_W, q_W;
  double theta;
};

/// The stand-in for a person's label: a sealing point on some object still in the kit.
std::optional<Eigen::Vector2i> BootstrapPoint(const sim::World& world, const g::Workspace& ws) {
  for (int i = 0; i < world.num_objects(); ++i) {
    if (world.ObjectPose(i).translation().x() > 0) continue;  // already in the object half
    if (const auto s_O = sim::OracleSuctionPoint(world, i)) {
      const Eigen::Vector2d rc = ws.CellOf((world.ObjectPose(i) * *s_O).head<2>());
      return Eigen::Vector2i(int(rc.x()), int(rc.y()));
    }
  }
  return std::nullopt;
}

/// Disassembly step k of sequence s: trial and error until one object is out of the kit (the
/// step written unless an earlier run wrote it) or the attempts are spent. `hm` and `truth`
/// are the cell's heightmap and label map, updated after a success. Returns false when the
/// step gave up.
bool DisassembleStep(SequenceCell& cell, int s, int k, int completed, double reach, const CollectorOptions& opt, Shared& shared, Rng& rng,
                     perception::Heightmap& hm, cv::Mat& truth, CollectionStats& st, std::vector<DoneStep>& done) {
  const g::Workspace ws(opt.workspace);
  const int n = cell.world.num_objects();
  std::vector<Eigen::Vector2d> failed;
  for (int attempt = 0; attempt < opt.max_attempts_per_step; ++attempt) {
    const bool bootstrap = s * n + k < opt.bootstrap_labels;
    std::optional<Eigen::Vector2i> p_cell;
    if (bootstrap) {
      p_cell = BootstrapPoint(cell.world, ws);
    } else if (opt.suction_model) {
      std::lock_guard<std::mutex> lock(shared.mutex);
      p_cell = ModelPoint(hm, ws, failed, *opt.suction_model);
    } else {
      p_cell = ExplorePoint(hm, ws, failed, opt, rng);
    }
    if (!p_cell) return false;
    const Eigen::Vector2i q_cell = SamplePlace(hm, ws, reach, opt.min_object_height, rng);
    robot::PickPlaceAction a;
    a.p_W = CellPoint(hm, ws, *p_cell);
    a.q_W = CellPoint(hm, ws, q_cell);
    a.theta = Uniform(rng, -M_PI, M_PI);
    Json poses_before = PosesJson(cell.world);
    const robot::PickPlaceResult r = cell.tool.Execute(a);
    ++st.suction_attempts;
    st.bootstrap_attempts += bootstrap;
    const Eigen::Vector2d p_rc(p_cell->x() + 0.5, p_cell->y() + 0.5);
    if (opt.online) {
      std::lock_guard<std::mutex> lock(shared.mutex);
      const std::vector<Eigen::Vector2d> hit = {p_rc}, none;
      opt.suction_model->UpdateSuction(perception::KitHalf(hm, ws), r.suction_sealed ? hit : none, r.suction_sealed ? none : hit,
                                       opt.online_learning_rate, opt.min_object_height, opt.seed * 1000003ULL + uint64_t(s));
      ++st.online_updates;
    }
    if (!r.suction_sealed) {
      failed.push_back(p_rc);
      continue;
    }
    ++st.suction_successes;
    st.bootstrap_successes += bootstrap;
    data::StepRecord rec;
    rec.step.before = hm;
    rec.step.p_rc = p_rc;
    rec.step.q_rc = Eigen::Vector2d(q_cell.x() + 0.5, q_cell.y() + 0.5);
    rec.step.theta = a.theta;
    rec.step.failed_rc = failed;
    rec.p_W = a.p_W;
    rec.q_W = a.q_W;
    rec.truth.labels_before = truth;
    rec.truth.object = cell.tool.last_object();
    hm = perception::ComputeHeightmap(cell.camera.Capture(), ws);
    truth = sim::HeightmapLabelMap(cell.camera, ws);
    rec.step.after = hm;
    rec.truth.labels_after = truth;
    rec.truth.poses = {{"before", std::move(poses_before)}, {"after", PosesJson(cell.world)}};
    if (k >= completed) {
      std::lock_guard<std::mutex> lock(shared.mutex);
      if (opt.abort_after_steps >= 0 && shared.written >= opt.abort_after_steps) throw std::runtime_error("collection aborted (test hook)");
      if (opt.cancelled && opt.cancelled()) throw Cancelled("collection cancelled; rerun with resume to continue");
      shared.writer->WriteStep(s, k, rec);
      ++shared.written;
    }
    done.push_back({a.p_W, a.q_W, a.theta});
    ++st.steps;
    return true;
  }
  return false;
}

/// The rewind: each object back from its place point to its pick point, turned back, in reverse
/// order; then the judge says whether the kit is whole again.
data::RewindRecord Rewind(SequenceCell& cell, const g::Workspace& ws, const std::vector<DoneStep>& done, perception::Heightmap& hm,
                          CollectionStats& st) {
  for (int k = int(done.size()) - 1; k >= 0; --k) {
    robot::PickPlaceAction a;
    const Eigen::Vector2d q_rc = ws.CellOf(done[k].q_W.head<2>());
    a.p_W = CellPoint(hm, ws, Eigen::Vector2i(int(q_rc.x()), int(q_rc.y())));
    a.q_W = done[k].p_W;
    a.theta = -done[k].theta;
    const robot::PickPlaceResult r = cell.tool.Execute(a);
    ++st.rewind_steps;
    if (r.suction_sealed) {
      const auto verdicts = sim::JudgeAll(cell.world);
      st.rewind_successes += cell.tool.last_object() >= 0 && verdicts[cell.tool.last_object()].success;
    }
    hm = perception::ComputeHeightmap(cell.camera.Capture(), ws);
  }
  const auto verdicts = sim::JudgeAll(cell.world);
  data::RewindRecord rewind;
  rewind.steps = st.rewind_steps;
  rewind.corrections = int(std::count_if(verdicts.begin(), verdicts.end(), [](const auto& v) { return !v.success; }));
  rewind.reset_by_rewind = rewind.corrections == 0;
  return rewind;
}

void RunSequence(const kits::KitModel& kit, int s, const CollectorOptions& opt, Shared& shared,
                 const std::function<void(int, int, const CollectionStats&)>& progress) {
  const g::Workspace ws(opt.workspace);
  Rng rng = MakeRng(opt.seed, uint64_t(s));
  SequenceCell cell(kit, ws, opt, s, rng);
  int completed = 0;
  {
    std::lock_guard<std::mutex> lock(shared.mutex);
    completed = shared.writer->CompletedSteps(s);
  }
  // A clearance disc for places: the largest object's reach from any cup point (its diameter).
  double reach = 0;
  for (const auto& o : kit.objects) {
    const g::Rect2 b = g::BoundingBox(o.footprint);
    reach = std::max(reach, std::hypot(b.width(), b.height()));
  }
  CollectionStats st;
  std::vector<DoneStep> done;
  perception::Heightmap hm = perception::ComputeHeightmap(cell.camera.Capture(), ws);
  cv::Mat truth = sim::HeightmapLabelMap(cell.camera, ws);
  for (int k = 0; k < cell.world.num_objects(); ++k)
    if (!DisassembleStep(cell, s, k, completed, reach, opt, shared, rng, hm, truth, st, done)) {
      ++st.gave_up;
      break;
    }
  const data::RewindRecord rewind = Rewind(cell, ws, done, hm, st);
  st.resets_by_rewind = rewind.reset_by_rewind;
  st.corrections = rewind.corrections;
  st.sequences = 1;
  std::lock_guard<std::mutex> lock(shared.mutex);
  shared.writer->FinishSequence(s, st.steps, st.suction_attempts, st.suction_successes, rewind,
                                {{"seed", opt.seed}, {"rng_index", s}, {"rewind_successes", st.rewind_successes},
                                 {"bootstrap_attempts", st.bootstrap_attempts}, {"bootstrap_successes", st.bootstrap_successes},
                                 {"gave_up", st.gave_up}, {"online_updates", st.online_updates},
                                 {"suction_source", opt.suction_model ? "model" : "exploration"}});
  if (opt.online) opt.suction_model->Save(shared.out / "online_model");
  shared.total += st;
  ++shared.done;
  if (progress) progress(shared.done, shared.owned, shared.total);
}

}  // namespace

CollectionStats& CollectionStats::operator+=(const CollectionStats& o) {
  sequences += o.sequences;
  steps += o.steps;
  suction_attempts += o.suction_attempts;
  suction_successes += o.suction_successes;
  bootstrap_attempts += o.bootstrap_attempts;
  bootstrap_successes += o.bootstrap_successes;
  rewind_steps += o.rewind_steps;
  rewind_successes += o.rewind_successes;
  resets_by_rewind += o.resets_by_rewind;
  corrections += o.corrections;
  gave_up += o.gave_up;
  online_updates += o.online_updates;
  return *this;
}

Json CollectionStats::ToJson() const {
  return {{"sequences", sequences},
          {"steps", steps},
          {"suction_attempts", suction_attempts},
          {"suction_successes", suction_successes},
          {"suction_success_rate", suction_attempts ? double(suction_successes) / suction_attempts : 0.0},
          {"bootstrap_attempts", bootstrap_attempts},
          {"bootstrap_successes", bootstrap_successes},
          {"rewind_steps", rewind_steps},
          {"rewind_successes", rewind_successes},
          {"resets_by_rewind", resets_by_rewind},
          {"corrections", corrections},
          {"gave_up", gave_up},
          {"online_updates", online_updates},
          {"seconds", seconds}};
}

std::pair<int, int> ParseShard(const std::string& text) {
  const size_t slash = text.find('/');
  int i = -1, n = -1;
  try {
    size_t used_i = 0, used_n = 0;
    if (slash != std::string::npos) {
      i = std::stoi(text.substr(0, slash), &used_i);
      n = std::stoi(text.substr(slash + 1), &used_n);
    }
    if (used_i != slash || used_n != text.size() - slash - 1) i = n = -1;
  } catch (const std::exception&) {
    i = n = -1;
  }
  if (n < 1 || i < 0 || i >= n) throw InputError(fmt::format("--shard '{}': expected I/N with 0 <= I < N (shard I of N machines)", text));
  return {i, n};
}

CollectionStats Collect(const kits::KitModel& kit, const std::filesystem::path& out, const CollectorOptions& opt,
                        const std::function<void(int, int, const CollectionStats&)>& progress) {
  if (opt.sequences < 1) throw InputError(fmt::format("--sequences: must be >= 1, got {}", opt.sequences));
  if (opt.workers < 1 || opt.workers > 64) throw InputError(fmt::format("--workers: must be in [1, 64], got {}", opt.workers));
  if (opt.bootstrap_labels < 0) throw InputError(fmt::format("--bootstrap-labels: must be >= 0, got {}", opt.bootstrap_labels));
  if (opt.online && !opt.suction_model) throw InputError("--online: needs a suction network (--suction-model MODEL)");
  if (opt.online && opt.workers != 1) throw InputError("--online: the network learns in sequence order; use --workers 1");
  if (opt.shard_count < 1 || opt.shard_index < 0 || opt.shard_index >= opt.shard_count)
    throw InputError(fmt::format("--shard: {}/{} is not a shard (I/N with 0 <= I < N)", opt.shard_index, opt.shard_count));
  if (opt.shard_count > opt.sequences)
    throw InputError(fmt::format("--shard: {} shards of {} sequences would leave some empty", opt.shard_count, opt.sequences));
  if (opt.online && opt.shard_count > 1) throw InputError("--online: the network learns in sequence order, across every sequence; it cannot be sharded");
  if (opt.suction_model && !opt.suction_model->Has("suction"))
    throw InputError("--suction-model: the model has no suction network (train it with --nets suction)");
  if (opt.suction_model && !g::SameGrid(opt.suction_model->info().workspace, opt.workspace))
    throw InputError(fmt::format("--suction-model: it was trained on {}, collection runs on {}", g::DescribeGrid(opt.suction_model->info().workspace),
                                 g::DescribeGrid(opt.workspace)));
  const auto t0 = std::chrono::steady_clock::now();
  const g::Workspace ws(opt.workspace);
  data::DatasetInfo info;
  info.kit = kit.name;
  info.kit_file = kit.path.string();
  info.seed = opt.seed;
  info.sequences = opt.sequences;
  info.shard_index = opt.shard_index;
  info.shard_count = opt.shard_count;
  info.workspace = ws.config();
  info.camera = {{"intrinsics", perception::ToJson(opt.camera.intrinsics)},
                 {"X_WC", geometry::ToJson(opt.camera.X_WC)},
                 {"sensor", perception::ToJson(opt.camera.sensor)}};
  const g::Pose2 X_WK = sim::FixedKitPoses({kit}, ws).front();
  info.kit_pose = {X_WK.x * 1e3, X_WK.y * 1e3, X_WK.yaw * 180 / M_PI};
  data::DatasetWriter writer(out, info, opt.resume);
  Shared shared;
  shared.writer = &writer;
  shared.out = out;
  std::vector<int> todo;
  for (int s = opt.shard_index; s < opt.sequences; s += opt.shard_count) {
    ++shared.owned;
    if (writer.SequenceComplete(s)) {
      ++shared.done;
      continue;
    }
    todo.push_back(s);
  }
  std::vector<std::thread> threads;
  std::exception_ptr failure;
  std::mutex failure_mutex;
  std::atomic<bool> failed{false};  // the other workers stop at their next sequence
  for (int w = 0; w < opt.workers; ++w)
    threads.emplace_back([&, w] {
      try {
        for (size_t i = size_t(w); i < todo.size() && !failed; i += size_t(opt.workers)) RunSequence(kit, todo[i], opt, shared, progress);
      } catch (...) {
        std::lock_guard<std::mutex> lock(failure_mutex);
        if (!failure) failure = std::current_exception();
        failed = true;
      }
    });
  for (auto& t : threads) t.join();
  if (failure) {
    try {
      std::rethrow_exception(failure);
    } catch (const WriteError& e) {  // a full disk: every complete step stays, the step in flight is gone
      throw WriteError(fmt::format("{}; collection stopped, its complete steps kept: free space and rerun with --resume", e.what()));
    }
  }
  shared.total.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  return shared.total;
}

}  // namespace form2fit::collect
