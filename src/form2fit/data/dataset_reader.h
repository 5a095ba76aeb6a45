#pragma once
/// Reading a dataset back (dataset.h, docs/DATASET.md): the trainers' and the benchmarks' view.

#include <filesystem>
#include <optional>
#include <utility>
#include <vector>

#include "form2fit/common/json.h"
#include "form2fit/data/dataset.h"
#include "form2fit/geometry/workspace.h"
#include "form2fit/perception/change_mask.h"

namespace form2fit::data {

/// Reads a dataset. Opening validates the manifest; each step is read on demand.
/// @throws InputError naming the file and field on any missing or corrupt file.
class DatasetReader {
 public:
  explicit DatasetReader(const std::filesystem::path& dir);
  const Json& manifest() const { return manifest_; }
  geometry::Workspace workspace() const { return workspace_; }
  /// (sequence, step) of every complete step listed in the manifest, optionally of one split:
  /// steps of unfinished sequences (a killed run) included, since their labels do not depend on
  /// the rewind.
  std::vector<std::pair<int, int>> Steps(std::optional<Split> split = std::nullopt) const;
  /// Reads every file of one step and recomputes its labels with TimeReversalLabels from the
  /// heightmaps and action read; the stored masks must equal the recomputed ones.
  /// @throws InputError listing every problem ("PATH: what is wrong", joined by "; ").
  StepSample ReadStep(int sequence, int step) const;

 private:
  std::filesystem::path dir_;
  Json manifest_;
  geometry::Workspace workspace_;
  perception::ChangeMaskOptions change_mask_;  // as the writer used them (manifest "change_mask")
};

}  // namespace form2fit::data
