#pragma once
/// From a kit to a model in one call (`form2fit learn`): self-supervised disassembly data
/// (collect/), the three networks trained on it (nn/trainer.h), and a short evaluation on held-out
/// test trials with both planners (eval/runner.h). What a user with their own parts runs after
/// `kits make`.
///
/// Everything lives under one folder, which is also the model directory:
///   OUT/learn.json   the run's options and each finished stage's summary (written atomically)
///   OUT/data/        the disassembly dataset (docs/DATASET.md)
///   OUT/model.json, suction.pt, place.pt, matching.pt, train_log.csv, checkpoint/   the model
///   OUT/evaluation.json   the test trials' reports, both planners
/// A killed run continues where it stopped when rerun with the same options: collection resumes
/// its unfinished sequences, training its last checkpoint, and finished stages are skipped; the
/// result equals an uninterrupted run's (without a time budget). Other options are refused.

#include <filesystem>
#include <functional>
#include <string>

#include "form2fit/common/json.h"
#include "form2fit/geometry/workspace.h"
#include "form2fit/perception/sensor_profile.h"
#include "form2fit/kits/kit_model.h"

namespace form2fit::learn {

struct LearnOptions {
  /// Disassembly sequences to collect (the paper: about 500 per kit). 300: the learn benchmark on
  /// fruits, tuning seeds 11 / 12, full planner 145 / 149 of 160 with 100, 150 / 155 with 300, at
  /// 40 s more collection (docs/BENCHMARKS.md).
  int sequences = 300;
  uint64_t seed = 1;          ///< collection and training seed (a development seed, < 1000).
  int workers = 2;            ///< collection workers (the data does not depend on them).
  std::string sensor = "structured-light";  ///< a profile name or FILE.json (docs/SENSORS.md).
  std::string profile = "cpu";              ///< network profile (docs/NETWORKS.md).
  geometry::WorkspaceConfig workspace;      ///< the heightmap grid of the data and the model.
  int steps = 0;              ///< optimiser steps per network (0: the profile's).
  /// A budget for the whole run in minutes (0: none). Training then gives each network a share of
  /// what collection left, less the evaluation's estimate (kEvalMinutesPerTrial per trial and
  /// planner): suction 15%, place 10%, matching what the two before it did not use, and ends a
  /// network at its first checkpoint past its share. Without `steps`, the matching network then
  /// has no step count of its own (kBudgetMatchingStepsFactor times the profile's at most): the
  /// budget decides. A run that hits the budget depends on the machine's speed.
  double minutes = 0;
  int eval_trials = 10;       ///< held-out test trials per planner at the end (0: no evaluation).
  int threads = 0;            ///< libtorch threads for training (0: every core).
  int checkpoint_every = 50;  ///< training checkpoints (what a killed run resumes from).
  bool progress = true;       ///< progress bars on stderr.
  /// For kill-and-resume tests: training throws as a killed process would stop after this many
  /// optimiser steps in this run (nn::TrainConfig::abort_after_steps); -1 never.
  int abort_after_train_steps = -1;
};

/// The matching network's steps under a budget without `steps`: at most this many times the
/// profile's (LearnOptions::minutes).
inline constexpr int kBudgetMatchingStepsFactor = 10;
/// The evaluation's share of a budget: minutes per test trial and planner (fruits on this
/// project's 2-core machine: 1 to 2.5 s a trial, docs/BENCHMARKS.md).
inline constexpr double kEvalMinutesPerTrial = 0.05;

/// One line per stage as it starts and ends ("learn: collect: ...").
using StageLog = std::function<void(const std::string& line)>;

/// Runs (or continues) the stages into `out` and returns the content of OUT/learn.json, with
/// "collect", "train" and "evaluate" summaries. `kit_spec` is what identifies the kit in the
/// state (its name or file). @throws InputError on bad options, or when OUT holds another run.
Json Learn(const kits::KitModel& kit, const std::string& kit_spec, const std::filesystem::path& out, const LearnOptions& options,
           const StageLog& log = {});

}  // namespace form2fit::learn
