#include "form2fit/data/dataset_check.h"

#include <cmath>
#include <vector>

#include <fmt/format.h>
#include <opencv2/core.hpp>

#include "form2fit/common/statistics.h"
#include "form2fit/data/dataset_format.h"
#include "form2fit/perception/change_mask.h"

namespace form2fit::data {

namespace fs = std::filesystem;
using format::SequenceDir;
using format::StepDir;
using format::ParseSplit;
using format::ManifestContents;
using format::ValidateManifest;
using format::StepRead;
using format::ReadStepFolder;

Json DatasetCheck::ToJson() const {
  auto figure = [](const std::optional<double>& v) { return v ? Json(*v) : Json(); };
  return {{"sequences", sequences},
          {"incomplete_sequences", incomplete_sequences},
          {"steps", steps},
          {"suction_attempts", suction_attempts},
          {"suction_successes", suction_successes},
          {"resets_by_rewind", resets_by_rewind},
          {"corrections", corrections},
          {"steps_with_truth", steps_with_truth},
          {"problems", problems},
          {"valid", valid()},
          {"hole_mask_iou_median", figure(hole_mask_iou_median)},
          {"object_mask_iou_median", figure(object_mask_iou_median)},
          {"correspondences_on_object", figure(correspondences_on_object)}};
}

DatasetCheck CheckDataset(const fs::path& dir) {
  DatasetCheck out;
  std::vector<std::string>& problems = out.problems;
  std::vector<double> hole_iou, object_iou;
  size_t mapped = 0, on_object = 0;
  auto report = [&] {
    if (!hole_iou.empty()) out.hole_mask_iou_median = Median(hole_iou);
    if (!object_iou.empty()) out.object_mask_iou_median = Median(object_iou);
    if (mapped > 0) out.correspondences_on_object = static_cast<double>(on_object) / static_cast<double>(mapped);
    return out;
  };

  const fs::path manifest_path = dir / "manifest.json";
  Json manifest;
  ManifestContents mc;
  try {
    manifest = ReadJsonFile(manifest_path);
    mc = ValidateManifest(manifest, manifest_path.string());
  } catch (const std::exception& e) {
    problems.push_back(e.what());
    return report();
  }
  const int half = mc.workspace.half_cols();

  for (const Json& entry : manifest.at("sequences")) {
    const int id = entry.at("id").get<int>();
    const int listed_steps = entry.at("steps").get<int>();
    const Split split = ParseSplit(JsonField(entry.at("split"), manifest_path.string(), "split"));
    const fs::path seq_dir = SequenceDir(dir, id);
    const fs::path seq_path = seq_dir / "sequence.json";
    bool complete = false;
    try {
      const Json sj = ReadJsonFile(seq_path);
      const JsonField root(sj, seq_path.string(), "");
      if (root.At("id").Integer() != id) root.At("id").Fail(fmt::format("is {}, the folder says {}", root.At("id").Integer(), id));
      complete = root.At("complete").Bool();
      if (complete != entry.at("complete").get<bool>())
        root.At("complete").Fail(fmt::format("is {}, manifest.json says {}", complete, entry.at("complete").get<bool>()));
      if (complete) {
        const int seq_steps = root.At("steps").Integer();
        if (seq_steps != listed_steps) root.At("steps").Fail(fmt::format("is {}, manifest.json lists {}", seq_steps, listed_steps));
        const int a = root.At("suction_attempts").Integer(), s = root.At("suction_successes").Integer();
        if (s > a) root.At("suction_successes").Fail(fmt::format("{} exceeds suction_attempts {}", s, a));
        const JsonField rw = root.At("rewind");
        const bool reset = rw.At("reset_by_rewind").Bool();
        const int c = rw.At("corrections").Integer();
        rw.At("steps").Integer();
        ++out.sequences;
        out.suction_attempts += a;
        out.suction_successes += s;
        out.resets_by_rewind += reset ? 1 : 0;
        out.corrections += c;
      } else {
        ++out.incomplete_sequences;
      }
    } catch (const std::exception& e) {
      problems.push_back(e.what());
    }

    for (int k = 0; k < listed_steps; ++k) {
      StepRead r;
      try {
        r = ReadStepFolder(dir, mc, id, k, split, problems);
      } catch (const std::exception& e) {
        problems.push_back(fmt::format("{}: {}", StepDir(dir, id, k).string(), e.what()));
        continue;
      }
      if (!r.sample) continue;
      ++out.steps;
      const StepSample& s = *r.sample;
      const int obj = s.record.truth.object;
      if (!r.has_truth || obj < 0) continue;
      ++out.steps_with_truth;
      const cv::Mat truth_hole = s.record.truth.labels_before.colRange(0, half) == obj;
      const cv::Mat truth_after = s.record.truth.labels_after.colRange(half, mc.workspace.cols()) == obj;
      hole_iou.push_back(perception::MaskIoU(s.labels.hole_mask, truth_hole));
      object_iou.push_back(perception::MaskIoU(s.labels.object_mask, truth_after));
      for (const Correspondence& c : s.labels.correspondences) {
        ++mapped;
        const int r0 = int(std::floor(c.object_rc.x())), c0 = int(std::floor(c.object_rc.y()));
        if (r0 >= 0 && r0 < truth_after.rows && c0 >= 0 && c0 < truth_after.cols && truth_after.at<uint8_t>(r0, c0)) ++on_object;
      }
    }
  }
  return report();
}

}  // namespace form2fit::data
