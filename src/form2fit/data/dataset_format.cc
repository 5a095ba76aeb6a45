#include "form2fit/data/dataset_format.h"

#include <cmath>
#include <functional>

#include <fmt/format.h>
#include <opencv2/imgproc.hpp>

#include "form2fit/common/error.h"
#include "form2fit/perception/heightmap.h"
#include "form2fit/perception/image_io.h"

namespace form2fit::data::format {

namespace fs = std::filesystem;

std::string SequenceDirName(int id) { return fmt::format("seq_{:06d}", id); }
std::string StepDirName(int step) { return fmt::format("step_{:02d}", step); }
fs::path SequenceDir(const fs::path& dir, int id) { return dir / SequenceDirName(id); }
fs::path StepDir(const fs::path& dir, int id, int step) { return SequenceDir(dir, id) / StepDirName(step); }

/// "seq_000012" -> 12; nullopt for anything else.
std::optional<int> ParseIndexedName(const std::string& name, const std::string& prefix, size_t digits) {
  if (name.size() != prefix.size() + digits || name.compare(0, prefix.size(), prefix) != 0) return std::nullopt;
  int value = 0;
  for (size_t i = prefix.size(); i < name.size(); ++i) {
    if (name[i] < '0' || name[i] > '9') return std::nullopt;
    value = value * 10 + (name[i] - '0');
  }
  return value;
}

Json PointJson(const Eigen::Vector2d& rc) { return Json::array({rc.x(), rc.y()}); }
Json PointLabelJson(const PointLabel& l) { return {{"rc", PointJson(l.rc)}, {"positive", l.positive}}; }
Json MmJson(const Eigen::Vector3d& p) { return Json::array({p.x() * kMmPerMetre, p.y() * kMmPerMetre, p.z() * kMmPerMetre}); }

Eigen::Vector2d ReadPoint(const JsonField& f) {
  f.ExpectArray(2);
  if (f.size() != 2) f.Fail(fmt::format("must be [row, col], got {}", f.json().dump()));
  return Eigen::Vector2d(f.At(size_t(0)).Number(), f.At(size_t(1)).Number());
}

Eigen::Vector3d ReadMm(const JsonField& f) {
  f.ExpectArray(3);
  if (f.size() != 3) f.Fail(fmt::format("must be [x, y, z] in mm, got {}", f.json().dump()));
  return Eigen::Vector3d(f.At(size_t(0)).Number(), f.At(size_t(1)).Number(), f.At(size_t(2)).Number()) / kMmPerMetre;
}

uint64_t ReadUnsigned(const JsonField& f) {
  if (!f.json().is_number_unsigned() && !(f.json().is_number_integer() && f.json().get<int64_t>() >= 0))
    f.Fail(fmt::format("must be a non-negative integer, got {}", f.json().dump()));
  return f.json().get<uint64_t>();
}

Json ChangeMaskJson(const perception::ChangeMaskOptions& o) {
  return {{"min_height_change_mm", o.min_height_change * kMmPerMetre},
          {"open_radius", o.open_radius},
          {"close_radius", o.close_radius},
          {"seed_search_radius", o.seed_search_radius}};
}

/// Reads an 8-bit 0/255 mask of the given size. @throws InputError naming the file.
cv::Mat ReadMask(const fs::path& path, int rows, int cols) {
  cv::Mat m = perception::ReadPngFile(path);
  if (m.type() != CV_8UC1)
    throw InputError(fmt::format("{}: expected an 8-bit 1-channel PNG, got {}", path.string(), perception::DescribeType(m.type())));
  if (m.rows != rows || m.cols != cols)
    throw InputError(fmt::format("{}: size {}x{} (rows x cols), expected {}x{}", path.string(), m.rows, m.cols, rows, cols));
  if (cv::countNonZero((m != 0) & (m != 255)) > 0) throw InputError(fmt::format("{}: values other than 0 and 255", path.string()));
  return m;
}

/// uint16 PNG (object + 1, 0 none) <-> CV_32SC1 (object, -1 none).
cv::Mat TruthToPng(const cv::Mat& labels, const std::string& what, int rows, int cols) {
  if (labels.type() != CV_32SC1 || labels.rows != rows || labels.cols != cols)
    throw InputError(fmt::format("WriteStep: truth.{} must be {}x{} 32-bit integer, got {}x{} {}", what, rows, cols, labels.rows,
                                 labels.cols, perception::DescribeType(labels.type())));
  double lo = 0, hi = 0;
  cv::minMaxLoc(labels, &lo, &hi);
  if (lo < -1 || hi > 65534) throw InputError(fmt::format("WriteStep: truth.{}: object indices must be in [-1, 65534], got [{}, {}]", what, lo, hi));
  cv::Mat out;
  labels.convertTo(out, CV_16UC1, 1.0, 1.0);
  return out;
}

cv::Mat ReadTruthPng(const fs::path& path, int rows, int cols) {
  const cv::Mat m = perception::ReadPngFile(path);
  if (m.type() != CV_16UC1)
    throw InputError(fmt::format("{}: expected a 16-bit 1-channel PNG, got {}", path.string(), perception::DescribeType(m.type())));
  if (m.rows != rows || m.cols != cols)
    throw InputError(fmt::format("{}: size {}x{} (rows x cols), expected {}x{}", path.string(), m.rows, m.cols, rows, cols));
  cv::Mat out;
  m.convertTo(out, CV_32SC1, 1.0, -1.0);
  return out;
}

/// Number of consecutive complete steps from step 0: a step counts when its step.json exists and
/// parses as a JSON object (step.json is written last, inside a folder renamed into place).
int CountCompleteSteps(const fs::path& seq_dir) {
  int k = 0;
  for (;; ++k) {
    const fs::path path = seq_dir / StepDirName(k) / "step.json";
    std::error_code ec;
    if (!fs::is_regular_file(path, ec)) break;
    try {
      if (!ReadJsonFile(path).is_object()) break;
    } catch (const InputError&) {
      break;
    }
  }
  return k;
}

std::optional<Json> ReadSequenceJson(const fs::path& seq_dir) {
  const fs::path path = seq_dir / "sequence.json";
  std::error_code ec;
  if (!fs::is_regular_file(path, ec)) return std::nullopt;
  try {
    Json j = ReadJsonFile(path);
    if (j.is_object()) return j;
  } catch (const InputError&) {
  }
  return std::nullopt;
}

Split ParseSplit(const JsonField& f) {
  const std::string s = f.String();
  for (Split split : {Split::kTrain, Split::kValid, Split::kTest})
    if (SplitName(split) == s) return split;
  f.Fail(fmt::format("must be \"train\", \"valid\" or \"test\", got \"{}\"", s));
}

/// Validates the manifest's fields. @throws InputError "DIR/manifest.json: FIELD: PROBLEM".
ManifestContents ValidateManifest(const Json& m, const std::string& where) {
  const JsonField root(m, where, "");
  root.ExpectObject();
  const std::string format = root.At("format").String();
  if (format != kFormat) root.At("format").Fail(fmt::format("must be \"{}\", got \"{}\"", kFormat, format));
  // Versions differ only in the heightmaps' unit, which each step's PREFIX_depth.json declares
  // (version 1: no such file, whole millimetres); ReadHeightmap handles both.
  const int version = root.At("version").Integer();
  if (version < kOldestDatasetVersion || version > kDatasetVersion)
    root.At("version").Fail(fmt::format("this reader knows versions {} to {}, got {}", kOldestDatasetVersion, kDatasetVersion, version));
  root.At("kit").String();
  ReadUnsigned(root.At("seed"));
  ManifestContents out;
  out.workspace = geometry::Workspace(geometry::WorkspaceConfigFromJson(root.At("workspace")));
  if (root.Has("change_mask")) {
    const JsonField cm = root.At("change_mask");
    out.change_mask.min_height_change = cm.At("min_height_change_mm").Number() / kMmPerMetre;
    out.change_mask.open_radius = cm.At("open_radius").Integer();
    out.change_mask.close_radius = cm.At("close_radius").Integer();
    out.change_mask.seed_search_radius = cm.At("seed_search_radius").Integer();
  }
  if (root.Has("shard")) {
    const JsonField sh = root.At("shard");
    out.shard_count = sh.At("count").Integer();
    out.shard_index = sh.At("index").Integer();
    if (out.shard_count < 2) sh.At("count").Fail(fmt::format("must be >= 2 (an unsharded dataset has no \"shard\"), got {}", out.shard_count));
    if (out.shard_index < 0 || out.shard_index >= out.shard_count)
      sh.At("index").Fail(fmt::format("must be in [0, {}), got {}", out.shard_count, out.shard_index));
  }
  const JsonField seqs = root.At("sequences");
  seqs.ExpectArray();
  for (size_t i = 0; i < seqs.size(); ++i) {
    const JsonField s = seqs.At(i);
    const int id = s.At("id").Integer();
    if (id < 0) s.At("id").Fail(fmt::format("must be >= 0, got {}", id));
    const std::string dir = s.At("dir").String();
    if (dir != SequenceDirName(id)) s.At("dir").Fail(fmt::format("must be \"{}\", got \"{}\"", SequenceDirName(id), dir));
    if (id % out.shard_count != out.shard_index)
      s.At("id").Fail(fmt::format("{} does not belong to shard {}/{} (ids with id % {} == {})", id, out.shard_index, out.shard_count, out.shard_count, out.shard_index));
    if (s.At("steps").Integer() < 0) s.At("steps").Fail("must be >= 0");
    ParseSplit(s.At("split"));
    s.At("complete").Bool();
  }
  return out;
}

StepRead ReadStepFolder(const fs::path& dataset_dir, const ManifestContents& mc, int sequence, int step, Split split,
                        std::vector<std::string>& problems) {
  StepRead out;
  const geometry::Workspace& ws = mc.workspace;
  const int rows = ws.rows(), cols = ws.cols(), half = ws.half_cols();
  const fs::path dir = StepDir(dataset_dir, sequence, step);
  const size_t problems_before = problems.size();
  auto attempt = [&](const std::function<void()>& f) {
    try {
      f();
    } catch (const InputError& e) {
      problems.push_back(e.what());
    } catch (const std::exception& e) {  // OpenCV or filesystem errors on odd files
      problems.push_back(fmt::format("{}: {}", dir.string(), e.what()));
    }
  };

  StepSample s;
  s.sequence = sequence;
  s.step = step;
  s.split = split;
  s.dir = dir;
  std::optional<size_t> stored_correspondences, stored_hole, stored_object;
  bool action_ok = false;
  attempt([&] {
    const fs::path path = dir / "step.json";
    const Json j = ReadJsonFile(path);
    const JsonField root(j, path.string(), "");
    root.ExpectObject();
    if (root.At("sequence").Integer() != sequence)
      root.At("sequence").Fail(fmt::format("is {}, the folder says {}", root.At("sequence").Integer(), sequence));
    if (root.At("step").Integer() != step) root.At("step").Fail(fmt::format("is {}, the folder says {}", root.At("step").Integer(), step));
    const JsonField a = root.At("action");
    s.record.step.p_rc = ReadPoint(a.At("p_rc"));
    s.record.step.q_rc = ReadPoint(a.At("q_rc"));
    s.record.step.theta = a.At("theta_rad").Number();
    const double deg = a.At("theta_deg").Number();
    if (std::abs(deg - s.record.step.theta * kDegPerRad) > kThetaDegTolerance)
      a.At("theta_deg").Fail(fmt::format("{} does not match theta_rad {} ({} degrees)", deg, s.record.step.theta, s.record.step.theta * kDegPerRad));
    const JsonField failed = a.At("failed_rc");
    failed.ExpectArray();
    for (size_t i = 0; i < failed.size(); ++i) s.record.step.failed_rc.push_back(ReadPoint(failed.At(i)));
    s.record.p_W = ReadMm(a.At("p_W_mm"));
    s.record.q_W = ReadMm(a.At("q_W_mm"));
    const JsonField l = root.At("labels");
    stored_correspondences = size_t(l.At("correspondences").Integer());
    stored_hole = size_t(l.At("hole_cells").Integer());
    stored_object = size_t(l.At("object_cells").Integer());
    action_ok = true;
  });
  for (const char* prefix : {"before", "after"})
    attempt([&] {
      perception::Heightmap hm = perception::ReadHeightmap(dir, prefix);
      if (hm.rows() != rows || hm.cols() != cols)
        throw InputError(fmt::format("{}: size {}x{} (rows x cols), the workspace grid is {}x{}",
                                     (dir / (std::string(prefix) + "_gray.png")).string(), hm.rows(), hm.cols(), rows, cols));
      (std::string(prefix) == "before" ? s.record.step.before : s.record.step.after) = hm;
    });
  const bool maps_ok = !s.record.step.before.gray.empty() && !s.record.step.after.gray.empty();

  cv::Mat hole, object;
  attempt([&] { hole = ReadMask(dir / "hole_mask.png", rows, half); });
  attempt([&] { object = ReadMask(dir / "object_mask.png", rows, cols - half); });

  attempt([&] {
    const fs::path path = dir / "truth" / "truth.json";
    const Json j = ReadJsonFile(path);
    const JsonField root(j, path.string(), "");
    s.record.truth.object = root.At("object").Integer();
    s.record.truth.poses = root.Has("poses") ? j.at("poses") : Json();
    if (root.At("labels").Bool()) {
      s.record.truth.labels_before = ReadTruthPng(dir / "truth" / "labels_before.png", rows, cols);
      s.record.truth.labels_after = ReadTruthPng(dir / "truth" / "labels_after.png", rows, cols);
      out.has_truth = true;
    }
  });

  if (action_ok && maps_ok) {
    attempt([&] {
      try {
        s.labels = TimeReversalLabels(s.record.step, ws, mc.change_mask);
      } catch (const InputError& e) {
        throw InputError(fmt::format("{}: action: {}", (dir / "step.json").string(), e.what()));
      }
      if (!hole.empty() && cv::countNonZero(hole != s.labels.hole_mask) > 0)
        problems.push_back(fmt::format("{}: differs in {} cells from the mask recomputed from the heightmaps and the action",
                                       (dir / "hole_mask.png").string(), cv::countNonZero(hole != s.labels.hole_mask)));
      if (!object.empty() && cv::countNonZero(object != s.labels.object_mask) > 0)
        problems.push_back(fmt::format("{}: differs in {} cells from the mask recomputed from the heightmaps and the action",
                                       (dir / "object_mask.png").string(), cv::countNonZero(object != s.labels.object_mask)));
      const fs::path sj = dir / "step.json";
      if (stored_correspondences && *stored_correspondences != s.labels.correspondences.size())
        problems.push_back(fmt::format("{}: labels.correspondences: {}, recomputed {}", sj.string(), *stored_correspondences,
                                       s.labels.correspondences.size()));
      if (stored_hole && *stored_hole != size_t(cv::countNonZero(s.labels.hole_mask)))
        problems.push_back(fmt::format("{}: labels.hole_cells: {}, recomputed {}", sj.string(), *stored_hole, cv::countNonZero(s.labels.hole_mask)));
      if (stored_object && *stored_object != size_t(cv::countNonZero(s.labels.object_mask)))
        problems.push_back(
            fmt::format("{}: labels.object_cells: {}, recomputed {}", sj.string(), *stored_object, cv::countNonZero(s.labels.object_mask)));
    });
  }
  if (problems.size() == problems_before) out.sample = std::move(s);
  return out;
}

std::string JoinProblems(const std::vector<std::string>& problems) {
  std::string all;
  for (size_t i = 0; i < problems.size(); ++i) all += (i ? "; " : "") + problems[i];
  return all;
}

}  // namespace form2fit::data::format
