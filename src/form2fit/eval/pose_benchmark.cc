#include "form2fit/eval/pose_benchmark.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <map>
#include <optional>

#include <fmt/format.h>
#include <opencv2/imgproc.hpp>

#include "form2fit/collect/collector.h"
#include "form2fit/common/error.h"
#include "form2fit/common/random.h"
#include "form2fit/common/version.h"
#include "form2fit/data/dataset_reader.h"
#include "form2fit/eval/add_metric.h"
#include "form2fit/eval/paper_figures.h"
#include "form2fit/nn/model.h"
#include "form2fit/perception/heightmap.h"
#include "form2fit/perception/heightmap_cues.h"
#include "form2fit/sim/object_alone.h"

namespace form2fit::eval {
namespace {
namespace fs = std::filesystem;
namespace g = geometry;

constexpr double kInf = std::numeric_limits<double>::infinity();

std::vector<double> Thresholds() {
  std::vector<double> t;
  for (int i = 0; i <= 50; ++i) t.push_back(kAddMaxThreshold * i / 50);
  return t;
}

g::RigidTransform PoseOf(const Json& poses, int object, const std::string& where) {
  for (const auto& p : poses)
    if (p.at("object").get<int>() == object) {
      const auto& mm = p.at("position_mm");
      g::RigidTransform X = g::RigidTransform::Identity();
      X.linear() = Eigen::AngleAxisd(p.at("yaw_deg").get<double>() * M_PI / 180, Eigen::Vector3d::UnitZ()).toRotationMatrix();
      X.translation() = Eigen::Vector3d(mm.at(0).get<double>(), mm.at(1).get<double>(), mm.at(2).get<double>()) * 1e-3;
      return X;
    }
  throw InputError(fmt::format("{}: truth.json: poses: no pose of object {}", where, object));
}

std::string NameOf(const Json& poses, int object, const std::string& where) {
  for (const auto& p : poses)
    if (p.at("object").get<int>() == object && p.contains("name")) return p.at("name").get<std::string>();
  throw InputError(fmt::format("{}: truth.json: poses: no name of object {} (a dataset from before 2026-12-14?)", where, object));
}

/// ORB-PE's prior knowledge of an object type: views of it alone on the object half at known
/// poses (settled in the cell), turned in steps so that some view resembles any observation.
struct CanonicalView {
  OrbView view;
  g::RigidTransform X_WC = g::RigidTransform::Identity();  ///< the canonical object's pose.
};
using Canonical = std::vector<CanonicalView>;

CanonicalView MakeCanonicalView(const kits::KitModel& kit, int object_type, double yaw, const g::Workspace& ws, const AddAucOptions& opt) {
  const g::Rect2 half = ws.object_half();
  CanonicalView c;
  const perception::Heightmap full = sim::RenderObjectAlone(kit, object_type, g::Pose2{half.center().x(), half.center().y(), yaw}, ws, opt.camera, &c.X_WC);
  const perception::Heightmap obj = perception::ObjectHalf(full, ws);
  c.view = MakeOrbView(obj, obj.height > sim::kAloneObjectMinHeight, ws, opt.orb);
  return c;
}

Canonical MakeCanonical(const kits::KitModel& kit, int object_type, const g::Workspace& ws, const AddAucOptions& opt) {
  Canonical views;
  for (int i = 0; i < opt.orb.canonical_views; ++i)
    views.push_back(MakeCanonicalView(kit, object_type, 2 * M_PI * i / opt.orb.canonical_views, ws, opt));
  return views;
}

/// Turn error above this (degrees, modulo the object's symmetry) counts as a flip.
constexpr double kFlipDeg = 150;

struct MethodStats {
  std::vector<double> errors;
  int flips = 0;  ///< estimates turned by more than kFlipDeg from the truth.
  void Add(double error, const std::optional<g::RigidTransform>& X_est, const g::RigidTransform& X_true, int symmetry) {
    errors.push_back(error);
    if (X_est && g::YawErrorModuloSymmetry(g::YawOf(*X_est), g::YawOf(X_true), symmetry) * 180 / M_PI > kFlipDeg) ++flips;
  }
  MethodAddAuc Summary(const std::vector<double>& thresholds) const {
    const auto valid = std::count_if(errors.begin(), errors.end(), [](double e) { return std::isfinite(e); });
    std::vector<double> sorted = errors;
    std::sort(sorted.begin(), sorted.end());
    MethodAddAuc out;
    out.auc = AreaUnderCurve(errors);
    out.valid = errors.empty() ? 0.0 : double(valid) / double(errors.size());
    if (!sorted.empty() && std::isfinite(sorted[sorted.size() / 2])) out.add_median_mm = sorted[sorted.size() / 2] * 1e3;
    out.flips = flips;
    out.accuracy = AccuracyCurve(errors, thresholds);
    return out;
  }
};

Json MethodJson(const MethodAddAuc& m) {
  return {{"auc", m.auc}, {"valid", m.valid}, {"add_median_mm", m.add_median_mm ? Json(*m.add_median_mm) : Json()}, {"flips", m.flips},
          {"accuracy", m.accuracy}};
}

Json ErrorJson(double e) { return std::isfinite(e) ? Json(e * 1e3) : Json(); }

/// The grid of every model (they must agree: the test sets are collected on it).
g::WorkspaceConfig ModelsGrid(const std::vector<KitUnderTest>& kits) {
  const g::WorkspaceConfig grid = nn::ReadModelInfo(kits.front().model).workspace;
  for (const auto& k : kits)
    if (const nn::ModelInfo info = nn::ReadModelInfo(k.model); !g::SameGrid(info.workspace, grid))
      throw InputError(fmt::format("{}: trained on {}, {} on {}", k.model.string(), g::DescribeGrid(info.workspace), kits.front().model.string(),
                                   g::DescribeGrid(grid)));
  return grid;
}

/// OUT/KIT/data for every kit, collected (or completed) by disassembly on the test seed.
std::vector<fs::path> CollectTestSets(const std::vector<KitUnderTest>& kits, const AddAucOptions& opt, const g::Workspace& ws) {
  std::vector<fs::path> dirs;
  for (const auto& k : kits) {
    const fs::path dir = opt.out / k.kit.name / "data";
    collect::CollectorOptions co;
    co.sequences = opt.sequences;
    co.seed = opt.seed;
    co.workers = opt.workers;
    co.camera = opt.camera;
    co.workspace = ws.config();
    co.resume = fs::exists(dir / "manifest.json");
    collect::Collect(k.kit, dir, co);
    dirs.push_back(dir);
  }
  return dirs;
}

/// One method's estimate of a step's pose change and its ADD error (infinite without one).
struct Estimate {
  std::optional<g::RigidTransform> X;
  double error = kInf;
};

/// What one kit's evaluation carries from step to step: the model, ORB-PE's canonical views and
/// the model points of each object type met so far, the three methods' statistics and the
/// steps' records.
struct KitRun {
  const kits::KitModel& kit;
  const nn::Model& model;
  const AddAucOptions& opt;
  const g::Workspace& ws;
  std::map<std::string, int> type_of;
  std::map<int, Canonical> canonical;
  std::map<int, std::vector<Eigen::Vector3d>> points;
  MethodStats f2f, orb, shaped;
  Json steps = Json::array();

  KitRun(const kits::KitModel& k, const nn::Model& m, const AddAucOptions& o, const g::Workspace& w) : kit(k), model(m), opt(o), ws(w) {
    for (size_t t = 0; t < kit.objects.size(); ++t) type_of[kit.objects[t].name] = static_cast<int>(t);
  }

  /// The three estimates of one test step, added to the statistics and the steps' records.
  void Step(const data::StepSample& s, int seq, int step) {
    const std::string where = s.dir.string();
    const int obj = s.record.truth.object;
    const Json& poses = s.record.truth.poses;
    if (obj < 0 || !poses.is_object() || !poses.contains("before") || !poses.contains("after"))
      throw InputError(fmt::format("{}: truth.json: poses: needs the moved object's poses before and after", where));
    const std::string name = NameOf(poses.at("after"), obj, where);
    const auto t = type_of.find(name);
    if (t == type_of.end()) throw InputError(fmt::format("{}: truth.json: object type \"{}\" is not in kit {}", where, name, kit.name));
    const int type_index = t->second;
    const kits::ObjectModel& type = kit.objects[type_index];
    if (!canonical.count(type_index)) {
      canonical[type_index] = MakeCanonical(kit, type_index, ws, opt);
      points[type_index] = ModelPoints(type);
    }
    const g::RigidTransform X_before = PoseOf(poses.at("before"), obj, where), X_after = PoseOf(poses.at("after"), obj, where);
    const perception::Heightmap& after = s.record.step.after;
    auto error_of = [&](const std::optional<g::RigidTransform>& X) { return X ? AddError(points[type_index], *X, X_before, type.symmetry) : kInf; };

    // Form2Fit: descriptors of the object and the hole it came from.
    planning::PoseEstimateOptions po = opt.pose;
    po.ransac.seed = MakeRng(opt.seed, uint64_t(seq) * 100 + uint64_t(step))();
    const planning::PoseEstimate e = planning::EstimatePose(model, after, s.labels.object_mask, s.labels.hole_mask, ws, po);
    Estimate f2f_e;
    if (e.valid) f2f_e.X = e.change * X_after;
    f2f_e.error = error_of(f2f_e.X);
    // The same, finished by the planner's shape fit: the footprint nudged into the empty hole.
    Estimate shape_e = f2f_e;
    planning::ShapeFit shape;
    if (opt.shape_fit && e.valid) {
      const std::vector<Eigen::Vector2d> footprint = perception::FootprintOf(s.labels.object_mask, ws, ws.half_cols());
      Eigen::Vector2d p = Eigen::Vector2d::Zero();
      for (const auto& w : footprint) p += w;
      p /= double(std::max<size_t>(1, footprint.size()));
      shape = planning::FitShape(footprint, p, e.fit.angle, e.fit.Apply(p), perception::KitHalf(after, ws), ws, opt.shape);
      if (shape.valid) {
        geometry::RigidFit2 fit = e.fit;
        fit.angle = shape.theta;
        fit.t = shape.q - Eigen::Rotation2Dd(shape.theta) * p;
        shape_e.X = planning::LiftToSpace(fit, e.dz) * X_after;
      }
    }
    shape_e.error = error_of(shape_e.X);

    // ORB-PE: the observed object against the canonical view with the most RANSAC inliers, whose
    // way into the slot is known (here: the object's true seat, so the baseline's prior is exact).
    OrbOptions oo = opt.orb;
    oo.ransac.seed = po.ransac.seed;
    const OrbView observed = MakeOrbView(perception::ObjectHalf(after, ws), s.labels.object_mask, ws, oo);
    OrbMatch m;
    const CanonicalView* best_view = nullptr;
    for (const CanonicalView& v : canonical[type_index]) {
      const OrbMatch mv = MatchOrb(observed, v.view, oo);
      if (mv.valid && (!m.valid || mv.fit.inliers > m.fit.inliers)) m = mv, best_view = &v;
    }
    Estimate orb_e;
    if (m.valid) {
      const g::RigidTransform observed_to_canonical = planning::LiftToSpace(m.fit, 0.0);  // both rest on the table
      orb_e.X = X_before * best_view->X_WC.inverse() * observed_to_canonical * X_after;
      orb_e.error = error_of(orb_e.X);
    }
    f2f.Add(f2f_e.error, f2f_e.X, X_before, type.symmetry);
    orb.Add(orb_e.error, orb_e.X, X_before, type.symmetry);
    shaped.Add(shape_e.error, shape_e.X, X_before, type.symmetry);
    steps.push_back({{"sequence", seq},
                     {"step", step},
                     {"object", name},
                     {"form2fit_add_mm", ErrorJson(f2f_e.error)},
                     {"form2fit_shape_fit_add_mm", ErrorJson(shape_e.error)},
                     {"shape_fit", shape.ToJson()},
                     {"orb_pe_add_mm", ErrorJson(orb_e.error)},
                     {"form2fit", e.ToJson()},
                     {"orb_pe", {{"keypoints", observed.keypoints.size()}, {"matches", m.matches}, {"inliers", m.fit.inliers}, {"valid", m.valid}}},
                     {"true_turn_deg", g::WrapAngle(g::YawOf(X_before) - g::YawOf(X_after)) * 180 / M_PI}});
  }
};

Json ConfigJson(const AddAucOptions& opt) {
  return {{"sequences", opt.sequences},
          {"seed", opt.seed},
          {"max_threshold_m", kAddMaxThreshold},
          {"form2fit_ransac_threshold_mm", opt.pose.ransac.inlier_threshold * 1e3},
          {"form2fit_consensus", opt.pose.consensus == planning::RotationConsensus::kDistanceThenVotes ? "distance_then_votes" : "translation_votes"},
          {"orb_features", opt.orb.features},
          {"orb_upsample", opt.orb.upsample},
          {"orb_canonical_views", opt.orb.canonical_views},
          {"orb_ransac_threshold_mm", opt.orb.ransac.inlier_threshold * 1e3},
          {"shape_fit", opt.shape_fit},
          {"shape_turns", opt.shape.turns},
          {"symmetry", "ADD over the object's declared rotational symmetries (kit file 'symmetry')"}};
}

}  // namespace

Json AddAucResult::ToJson() const {
  Json out;
  out["kits"] = Json::object();
  for (const KitAddAuc& k : kits) {
    Json kj;
    kj["form2fit"] = MethodJson(k.form2fit);
    kj["orb_pe"] = MethodJson(k.orb_pe);
    if (k.form2fit_shape_fit) kj["form2fit_shape_fit"] = MethodJson(*k.form2fit_shape_fit);
    kj["steps"] = k.steps;
    kj["model"] = k.model.string();
    kj["data"] = k.data.string();
    if (k.paper) kj["paper"] = {{"form2fit", k.paper->form2fit}, {"orb_pe", k.paper->orb_pe}};
    out["kits"][k.kit] = kj;
  }
  out["mean"] = {{"form2fit", mean_form2fit}, {"orb_pe", mean_orb_pe}};
  if (mean_form2fit_shape_fit) out["mean"]["form2fit_shape_fit"] = *mean_form2fit_shape_fit;
  out["paper_mean"] = {{"form2fit", 0.094}, {"orb_pe", 0.089}};
  out["thresholds_m"] = thresholds_m;
  out["config"] = config;
  out["commit"] = commit;
  return out;
}

AddAucResult EvalAddAuc(const std::vector<KitUnderTest>& kits, const AddAucOptions& opt, const std::function<void(int, int)>& progress) {
  if (kits.empty()) throw InputError("eval add-auc: --kit: no kit given");
  if (opt.out.empty()) throw InputError("eval add-auc: --out: a directory is needed for the test sequences");
  if (opt.sequences < 1) throw InputError(fmt::format("eval add-auc: --sequences: must be >= 1, got {}", opt.sequences));
  const g::Workspace ws(ModelsGrid(kits));
  AddAucResult out;
  out.thresholds_m = Thresholds();

  // 1. The test sets (collection is quick next to the networks).
  const std::vector<fs::path> data_dirs = CollectTestSets(kits, opt, ws);
  std::vector<data::DatasetReader> readers;
  for (const auto& d : data_dirs) readers.emplace_back(d);
  int total = 0, done = 0;
  for (const auto& r : readers) total += static_cast<int>(r.Steps().size());

  // 2. Every step of every kit by the three methods.
  double sum_f2f = 0, sum_orb = 0, sum_shape = 0;
  for (size_t ki = 0; ki < kits.size(); ++ki) {
    const kits::KitModel& kit = kits[ki].kit;
    const nn::Model model = nn::Model::Load(kits[ki].model);
    if (!model.Has("matching")) throw InputError(fmt::format("{}: the model has no matching network", kits[ki].model.string()));
    KitRun run(kit, model, opt, ws);
    for (const auto& [seq, step] : readers[ki].Steps()) {
      run.Step(readers[ki].ReadStep(seq, step), seq, step);
      ++done;
      if (progress) progress(done, total);
    }
    KitAddAuc k;
    k.kit = kit.name;
    k.steps = static_cast<int>(run.steps.size());
    k.form2fit = run.f2f.Summary(out.thresholds_m);
    k.orb_pe = run.orb.Summary(out.thresholds_m);
    if (opt.shape_fit) k.form2fit_shape_fit = run.shaped.Summary(out.thresholds_m);
    k.model = kits[ki].model;
    k.data = data_dirs[ki];
    k.paper = PaperAddAuc(kit.name);
    WriteJsonFile(opt.out / kit.name / "steps.json", run.steps);
    sum_f2f += k.form2fit.auc;
    sum_orb += k.orb_pe.auc;
    if (opt.shape_fit) sum_shape += k.form2fit_shape_fit->auc;
    out.kits.push_back(std::move(k));
  }
  out.mean_form2fit = sum_f2f / double(kits.size());
  out.mean_orb_pe = sum_orb / double(kits.size());
  if (opt.shape_fit) out.mean_form2fit_shape_fit = sum_shape / double(kits.size());
  out.config = ConfigJson(opt);
  out.commit = BuildCommit();
  return out;
}

cv::Mat DrawAddCurves(const Json& result) {
  const int W = 800, H = 480, left = 70, right = 250, top = 40, bottom = 60;
  cv::Mat img(H, W, CV_8UC3, cv::Scalar(255, 255, 255));
  const int pw = W - left - right, ph = H - top - bottom;
  auto to_px = [&](double t, double a) { return cv::Point(left + int(std::lround(t / kAddMaxThreshold * pw)), top + int(std::lround((1 - a) * ph))); };
  const cv::Scalar axis(0, 0, 0), grid(225, 225, 225);
  for (int i = 0; i <= 10; ++i) {
    cv::line(img, to_px(kAddMaxThreshold * i / 10, 0), to_px(kAddMaxThreshold * i / 10, 1), grid, 1);
    cv::line(img, to_px(0, i / 10.0), to_px(kAddMaxThreshold, i / 10.0), grid, 1);
    cv::putText(img, fmt::format("{}", i), to_px(kAddMaxThreshold * i / 10, 0) + cv::Point(-5, 18), cv::FONT_HERSHEY_SIMPLEX, 0.4, axis, 1,
                cv::LINE_AA);
    cv::putText(img, fmt::format("{:.1f}", i / 10.0), to_px(0, i / 10.0) + cv::Point(-32, 4), cv::FONT_HERSHEY_SIMPLEX, 0.4, axis, 1, cv::LINE_AA);
  }
  cv::rectangle(img, to_px(0, 1), to_px(kAddMaxThreshold, 0), axis, 1);
  cv::putText(img, "ADD threshold (cm)", cv::Point(left + pw / 2 - 70, H - 20), cv::FONT_HERSHEY_SIMPLEX, 0.5, axis, 1, cv::LINE_AA);
  cv::putText(img, "accuracy", cv::Point(8, top - 8), cv::FONT_HERSHEY_SIMPLEX, 0.45, axis, 1, cv::LINE_AA);
  cv::putText(img, "ADD accuracy (solid: Form2Fit, dashed: ORB-PE, thin: Form2Fit + shape fit)", cv::Point(left + 10, 18), cv::FONT_HERSHEY_SIMPLEX,
              0.45, axis, 1, cv::LINE_AA);
  const std::vector<cv::Scalar> colours = {{180, 119, 31}, {14, 127, 255}, {44, 160, 44}, {40, 39, 214}, {189, 103, 148}, {75, 86, 140}};
  const std::vector<double> t = result.at("thresholds_m").get<std::vector<double>>();
  int row = 0;
  size_t k = 0;
  for (const auto& [name, kj] : result.at("kits").items()) {
    const cv::Scalar colour = colours[k++ % colours.size()];
    for (const char* method : {"form2fit", "orb_pe", "form2fit_shape_fit"}) {
      if (!kj.contains(method)) continue;
      const std::vector<double> a = kj.at(method).at("accuracy").get<std::vector<double>>();
      const std::string m = method;
      const bool dashed = m == "orb_pe";
      const int width = m == "form2fit" ? 2 : 1;
      for (size_t i = 1; i < a.size() && i < t.size(); ++i)
        if (!dashed || i % 2) cv::line(img, to_px(t[i - 1], a[i - 1]), to_px(t[i], a[i]), colour, width, cv::LINE_AA);
      const int y = top + 14 + 18 * row++;
      if (dashed) {
        for (int x0 : {12, 22, 32}) cv::line(img, cv::Point(W - right + x0, y - 4), cv::Point(W - right + x0 + 5, y - 4), colour, width, cv::LINE_AA);
      } else {
        cv::line(img, cv::Point(W - right + 12, y - 4), cv::Point(W - right + 36, y - 4), colour, width, cv::LINE_AA);
      }
      cv::putText(img, fmt::format("{} {} {:.3f}", name, dashed ? "ORB" : m == "form2fit" ? "F2F" : "F2F+sf", kj.at(method).at("auc").get<double>()),
                  cv::Point(W - right + 40, y), cv::FONT_HERSHEY_SIMPLEX, 0.38, axis, 1, cv::LINE_AA);
    }
  }
  return img;
}

}  // namespace form2fit::eval
