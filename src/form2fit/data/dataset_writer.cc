#include "form2fit/data/dataset_writer.h"

#include <algorithm>
#include <map>

#include <fmt/format.h>
#include <opencv2/core.hpp>

#include "form2fit/common/error.h"
#include "form2fit/data/dataset_format.h"
#include "form2fit/perception/image_io.h"

namespace form2fit::data {

namespace fs = std::filesystem;
using format::kFormat;
using format::kDegPerRad;
using format::SequenceDirName;
using format::StepDirName;
using format::SequenceDir;
using format::ParseIndexedName;
using format::PointJson;
using format::PointLabelJson;
using format::MmJson;
using format::ReadUnsigned;
using format::ChangeMaskJson;
using format::TruthToPng;
using format::CountCompleteSteps;
using format::ReadSequenceJson;
using format::ValidateManifest;

namespace {

/// The manifest's "shard" of a sharded collection, null otherwise.
Json ShardJson(const DatasetInfo& info) {
  if (info.shard_count <= 1) return Json();
  return {{"index", info.shard_index}, {"count", info.shard_count}};
}

}  // namespace

DatasetWriter::DatasetWriter(const fs::path& dir, const DatasetInfo& info, bool resume) : dir_(dir), info_(info) {
  const geometry::Workspace ws(info.workspace);  // validates the grid
  if (info.kit.empty()) throw InputError(fmt::format("{}: DatasetInfo.kit: must name the kit", dir.string()));
  if (info.shard_count < 1 || info.shard_index < 0 || info.shard_index >= info.shard_count)
    throw InputError(fmt::format("--shard: {}/{} is not a shard (I/N with 0 <= I < N)", info.shard_index, info.shard_count));
  const fs::path manifest_path = dir / "manifest.json";
  std::error_code ec;
  const bool exists = fs::exists(manifest_path, ec);
  if (exists && !resume) throw InputError(fmt::format("{}: already holds a dataset; use --resume or another --out", dir.string()));
  fs::create_directories(dir, ec);
  if (ec) throw InputError(fmt::format("{}: cannot create directory: {}", dir.string(), ec.message()));

  std::map<int, Json> sequences;
  if (exists) {
    const Json old = ReadJsonFile(manifest_path);
    const JsonField root(old, manifest_path.string(), "");
    ValidateManifest(old, manifest_path.string());
    const std::string kit = root.At("kit").String();
    if (kit != info.kit) root.At("kit").Fail(fmt::format("is \"{}\", resuming with \"{}\"", kit, info.kit));
    const uint64_t seed = ReadUnsigned(root.At("seed"));
    if (seed != info.seed) root.At("seed").Fail(fmt::format("is {}, resuming with {}", seed, info.seed));
    const JsonField w = root.At("workspace");
    if (!geometry::SameGrid(geometry::WorkspaceConfigFromJson(w), info.workspace))
      w.Fail(fmt::format("is {}, resuming with {}", old.at("workspace").dump(), geometry::DescribeGrid(info.workspace)));
    const Json shard_on_disk = old.value("shard", Json());
    if (shard_on_disk != ShardJson(info))
      throw InputError(fmt::format("{}: shard: is {}, resuming as {}: resume each shard into its own --out", manifest_path.string(),
                                   shard_on_disk.dump(), ShardJson(info).dump()));
    if (old.value("camera", Json()) != info.camera) {
      auto sensor = [](const Json& camera) {
        return camera.contains("sensor") ? camera["sensor"].value("name", std::string("custom")) : std::string("ideal (no sensor recorded)");
      };
      root.At("camera").Fail(fmt::format("differs from this run's (sensor {} on disk, {} now): collect into another --out",
                                         sensor(old.value("camera", Json::object())), sensor(info.camera)));
    }
    // Stale temporaries of a killed run (the step in flight, a half-written JSON) go; what is
    // complete is read back from disk, which the manifest may trail by one step.
    for (const auto& entry : fs::directory_iterator(dir)) {
      const std::string name = entry.path().filename().string();
      if (name.size() > 4 && name.compare(name.size() - 4, 4, ".tmp") == 0) {
        fs::remove_all(entry.path());
        continue;
      }
      const auto id = ParseIndexedName(name, "seq_", 6);
      if (!id || !entry.is_directory()) continue;
      for (const auto& sub : fs::directory_iterator(entry.path())) {
        const std::string sname = sub.path().filename().string();
        if (sname.size() > 4 && sname.compare(sname.size() - 4, 4, ".tmp") == 0) fs::remove_all(sub.path());
      }
      const std::optional<Json> sj = ReadSequenceJson(entry.path());
      int steps = CountCompleteSteps(entry.path());
      const bool complete = sj && sj->value("complete", false) == true;
      // A finished sequence lists the steps FinishSequence was given (never more than on disk).
      if (complete && sj->contains("steps") && sj->at("steps").is_number_integer()) steps = std::min(steps, sj->at("steps").get<int>());
      sequences[*id] = {{"id", *id}, {"dir", name}, {"steps", steps}, {"split", SplitName(SplitOf(*id))}, {"complete", complete}};
    }
  }
  manifest_ = {{"format", kFormat},
               {"version", kDatasetVersion},
               {"kit", info.kit},
               {"kit_file", info.kit_file},
               {"seed", info.seed},
               {"sequences_requested", info.sequences},
               {"workspace", geometry::ToJson(info.workspace)},
               {"camera", info.camera},
               {"kit_pose", info.kit_pose},
               {"change_mask", ChangeMaskJson(perception::ChangeMaskOptions{})},
               {"sequences", Json::array()}};
  if (info.shard_count > 1) manifest_["shard"] = ShardJson(info);
  for (auto& [id, s] : sequences) manifest_["sequences"].push_back(s);
  WriteManifest();
}

int DatasetWriter::CompletedSteps(int sequence_id) const { return CountCompleteSteps(SequenceDir(dir_, sequence_id)); }

bool DatasetWriter::SequenceComplete(int sequence_id) const {
  const std::optional<Json> sj = ReadSequenceJson(SequenceDir(dir_, sequence_id));
  return sj && sj->value("complete", false) == true;
}

void DatasetWriter::WriteManifest() { WriteJsonFile(dir_ / "manifest.json", manifest_); }

void DatasetWriter::WriteStep(int sequence_id, int index, const StepRecord& record) {
  if (sequence_id < 0 || index < 0 || index > 99)
    throw InputError(fmt::format("WriteStep: sequence {} step {}: ids must be >= 0 and steps < 100", sequence_id, index));
  const geometry::Workspace ws(info_.workspace);
  const int rows = ws.rows(), cols = ws.cols();
  const fs::path seq_dir = SequenceDir(dir_, sequence_id);
  const fs::path final_dir = seq_dir / StepDirName(index);
  // Labels from the heights as they will be read back (0.1 mm), so that files and labels agree exactly.
  DisassemblyStep step = record.step;
  step.before = perception::QuantiseHeightmap(record.step.before, final_dir / "before_depth.png");
  step.after = perception::QuantiseHeightmap(record.step.after, final_dir / "after_depth.png");
  const StepLabels labels = TimeReversalLabels(step, ws);

  fs::path tmp_dir = final_dir;
  tmp_dir += ".tmp";
  std::error_code ec;
  fs::remove_all(tmp_dir, ec);
  // A write that fails (a full disk) takes the whole step folder with it: nothing half-written stays.
  try {
    fs::create_directories(tmp_dir / "truth", ec);
    if (ec) throw WriteError(fmt::format("{}: cannot create directory: {}", tmp_dir.string(), ec.message()));

    perception::WriteHeightmap(tmp_dir, "before", step.before);
    perception::WriteHeightmap(tmp_dir, "after", step.after);
    perception::WritePngFile(tmp_dir / "hole_mask.png", labels.hole_mask);
    perception::WritePngFile(tmp_dir / "object_mask.png", labels.object_mask);
    const bool has_truth = !record.truth.labels_before.empty() || !record.truth.labels_after.empty();
    if (has_truth) {
      perception::WritePngFile(tmp_dir / "truth" / "labels_before.png", TruthToPng(record.truth.labels_before, "labels_before", rows, cols));
      perception::WritePngFile(tmp_dir / "truth" / "labels_after.png", TruthToPng(record.truth.labels_after, "labels_after", rows, cols));
    }
    WriteJsonFile(tmp_dir / "truth" / "truth.json",
                  {{"object", record.truth.object},
                   {"labels", has_truth},
                   {"encoding", "labels_*.png: uint16, object index + 1 per heightmap cell, 0 = no object"},
                   {"poses", record.truth.poses}});

    Json failed = Json::array();
    for (const auto& f : step.failed_rc) failed.push_back(PointJson(f));
    Json suction_kit = Json::array();
    for (const auto& l : labels.suction_kit) suction_kit.push_back(PointLabelJson(l));
    const Json step_json = {
        {"sequence", sequence_id},
        {"step", index},
        {"kit", info_.kit},
        {"seed", info_.seed},
        {"rng_stream", sequence_id},
        {"action",
         {{"p_rc", PointJson(step.p_rc)},
          {"q_rc", PointJson(step.q_rc)},
          {"theta_rad", step.theta},
          {"theta_deg", step.theta * kDegPerRad},
          {"failed_rc", failed},
          {"p_W_mm", MmJson(record.p_W)},
          {"q_W_mm", MmJson(record.q_W)}}},
        {"labels",
         {{"suction_kit", suction_kit},
          {"suction_object", PointLabelJson(labels.suction_object)},
          {"place", PointLabelJson(labels.place)},
          {"theta_rad", labels.theta},
          {"hole_cells", cv::countNonZero(labels.hole_mask)},
          {"object_cells", cv::countNonZero(labels.object_mask)},
          {"correspondences", labels.correspondences.size()}}}};
    WriteJsonFile(tmp_dir / "step.json", step_json);  // last: the step is complete once this exists
  } catch (const WriteError&) {
    fs::remove_all(tmp_dir, ec);
    throw;
  }

  std::lock_guard<std::mutex> lock(mutex_);
  fs::remove_all(final_dir, ec);
  fs::rename(tmp_dir, final_dir);

  // sequence.json and the manifest, from what is on disk now.
  Json seq = ReadSequenceJson(seq_dir).value_or(Json::object());
  const int steps = CountCompleteSteps(seq_dir);
  seq["id"] = sequence_id;
  seq["kit"] = info_.kit;
  if (!seq.contains("seed")) seq["seed"] = info_.seed;
  seq["rng_stream"] = sequence_id;
  seq["steps"] = steps;
  seq["complete"] = false;  // a step written to a finished sequence re-opens it until FinishSequence
  if (!seq.contains("rewind")) seq["rewind"] = nullptr;
  if (!seq.contains("suction_attempts")) seq["suction_attempts"] = nullptr;
  if (!seq.contains("suction_successes")) seq["suction_successes"] = nullptr;
  if (!seq.contains("kit_pose")) seq["kit_pose"] = info_.kit_pose;
  WriteJsonFile(seq_dir / "sequence.json", seq);
  UpdateManifestEntry(sequence_id, steps, false);
}

void DatasetWriter::FinishSequence(int sequence_id, int steps, int suction_attempts, int suction_successes, const RewindRecord& rewind,
                                   const Json& extra) {
  if (sequence_id < 0) throw InputError(fmt::format("FinishSequence: sequence id must be >= 0, got {}", sequence_id));
  const fs::path seq_dir = SequenceDir(dir_, sequence_id);
  std::lock_guard<std::mutex> lock(mutex_);
  std::error_code ec;
  fs::create_directories(seq_dir, ec);
  if (ec) throw InputError(fmt::format("{}: cannot create directory: {}", seq_dir.string(), ec.message()));
  const int on_disk = CountCompleteSteps(seq_dir);
  if (on_disk < steps)
    throw InputError(fmt::format("FinishSequence: sequence {}: {} steps reported, {} complete on disk", sequence_id, steps, on_disk));
  Json seq = ReadSequenceJson(seq_dir).value_or(Json::object());
  seq["id"] = sequence_id;
  seq["kit"] = info_.kit;
  seq["seed"] = extra.is_object() && extra.contains("seed") ? extra.at("seed") : Json(info_.seed);
  seq["rng_stream"] = sequence_id;
  seq["steps"] = steps;
  seq["complete"] = true;
  seq["rewind"] = {{"steps", rewind.steps}, {"reset_by_rewind", rewind.reset_by_rewind}, {"corrections", rewind.corrections}};
  seq["suction_attempts"] = suction_attempts;
  seq["suction_successes"] = suction_successes;
  seq["kit_pose"] = info_.kit_pose;
  seq["extra"] = extra;
  WriteJsonFile(seq_dir / "sequence.json", seq);
  UpdateManifestEntry(sequence_id, steps, true);
}

void DatasetWriter::UpdateManifestEntry(int sequence_id, int steps, bool complete) {
  Json& seqs = manifest_["sequences"];
  const Json entry = {{"id", sequence_id}, {"dir", SequenceDirName(sequence_id)}, {"steps", steps},
                      {"split", SplitName(SplitOf(sequence_id))}, {"complete", complete}};
  auto it = std::find_if(seqs.begin(), seqs.end(), [&](const Json& s) { return s.at("id") == sequence_id; });
  if (it != seqs.end()) {
    *it = entry;
  } else {
    auto pos = std::find_if(seqs.begin(), seqs.end(), [&](const Json& s) { return s.at("id").get<int>() > sequence_id; });
    seqs.insert(pos, entry);
  }
  WriteManifest();
}

}  // namespace form2fit::data
