#pragma once
/// `data check`: every file of a dataset validated, with counts and label quality.

#include <filesystem>
#include <optional>
#include <string>
#include <vector>

#include "form2fit/common/json.h"

namespace form2fit::data {

/// What `data check` found: counts, label quality and every problem.
struct DatasetCheck {
  int sequences = 0;             ///< finished sequences (their sequence.json gives the counts below).
  int incomplete_sequences = 0;
  int steps = 0;                 ///< readable steps of all sequences.
  int suction_attempts = 0, suction_successes = 0;
  int resets_by_rewind = 0, corrections = 0;
  int steps_with_truth = 0;
  std::vector<std::string> problems;  ///< "FILE: message"; empty when valid.
  /// Medians of the masks' IoU against ground truth, and the fraction of mapped correspondence
  /// pixels on the ground-truth object; none without ground truth.
  std::optional<double> hole_mask_iou_median, object_mask_iou_median, correspondences_on_object;

  bool valid() const { return problems.empty(); }
  /// The keys `data check --json` prints: the fields' names, "valid", null for a missing figure.
  Json ToJson() const;
};

/// Validates every file and computes counts and label quality. Never throws on a bad dataset:
/// every problem is listed.
DatasetCheck CheckDataset(const std::filesystem::path& dir);

}  // namespace form2fit::data
