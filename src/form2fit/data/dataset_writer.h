#pragma once
/// Writing a dataset (dataset.h, docs/DATASET.md) atomically and resumably: what the collector uses.

#include <filesystem>
#include <mutex>

#include "form2fit/common/json.h"
#include "form2fit/data/dataset.h"

namespace form2fit::data {

/// Writes a dataset; every file goes through a temporary name and a rename. A step folder is
/// complete once its step.json exists (written last). Sequence folders and the manifest are
/// rewritten after every step, so a killed run loses at most the step in flight.
class DatasetWriter {
 public:
  /// Creates DIR (must not hold a dataset unless resume is true, in which case the manifest must
  /// match `info`'s kit, seed and workspace grid). On resume, stale `*.tmp` files and step
  /// folders of a killed run are removed and the manifest is rebuilt from the steps on disk; a
  /// resume on a DIR without manifest.json starts a new dataset.
  /// @throws InputError "DIR: already holds a dataset; use --resume or another --out", or
  /// "DIR/manifest.json: FIELD: ..." on a corrupt manifest or a kit/seed/workspace mismatch.
  DatasetWriter(const std::filesystem::path& dir, const DatasetInfo& info, bool resume);

  /// Steps already complete in sequence `id` (0 if none), for resuming: consecutive steps from 0
  /// whose step.json exists and parses, read from disk.
  int CompletedSteps(int sequence_id) const;
  /// True if sequence `id` was finished (rewound) in an earlier run.
  bool SequenceComplete(int sequence_id) const;

  /// Writes step `index` (0-99) of sequence `id` into step_KK.tmp/, renamed to step_KK/ once
  /// step.json (last) is written; an existing step_KK/ is replaced. Labels are computed by
  /// TimeReversalLabels on the heights as stored (perception::QuantiseHeightmap, 0.1 mm), so the
  /// reader recomputes exactly the same masks. Then sequence.json and the manifest are rewritten. Thread-safe.
  /// @throws InputError on an action outside its half, bad heightmaps or truth maps.
  void WriteStep(int sequence_id, int index, const StepRecord& record);
  /// Marks a sequence complete with its rewind outcome and attempt counts. `extra` is stored as
  /// sequence.json "extra"; its "seed", if any, becomes sequence.json "seed" (else the dataset
  /// seed; the sequence's stream is MakeRng(seed, id), "rng_stream"). Thread-safe.
  /// @throws InputError if fewer than `steps` steps are complete on disk.
  void FinishSequence(int sequence_id, int steps, int suction_attempts, int suction_successes, const RewindRecord& rewind,
                      const Json& extra = Json::object());

 private:
  std::filesystem::path dir_;
  DatasetInfo info_;
  Json manifest_;
  std::mutex mutex_;  // WriteStep and FinishSequence may be called from several workers.
  void WriteManifest();
  void UpdateManifestEntry(int sequence_id, int steps, bool complete);  // with mutex_ held
};

}  // namespace form2fit::data
