#pragma once
/// `form2fit demo`: the whole idea on one kit of the simulated cell. Disassembly data by trial and
/// error, the networks learned from it (the shipped model fine-tuned, or trained from nothing),
/// and the kit assembled at random poses with what was learned, beside the oracle and random
/// policies through the same loop and judge. The choices a demo makes (how much data, how many
/// steps) live here; the CLI prints.

#include <filesystem>
#include <functional>
#include <optional>
#include <string>

#include "form2fit/collect/collector.h"
#include "form2fit/eval/runner.h"
#include "form2fit/eval/trial_report.h"
#include "form2fit/geometry/workspace.h"
#include "form2fit/kits/kit_model.h"
#include "form2fit/nn/trainer.h"

namespace form2fit::learn {

struct DemoOptions {
  std::filesystem::path out = "out/demo";  ///< OUT/scene, OUT/data, OUT/model, OUT/assembly.
  int trials = 8;                          ///< assembly trials per policy.
  int sequences = 0;                       ///< 0: kFineTuneSequences, or kScratchSequences from scratch.
  int steps = 0;                           ///< 0: kFineTuneSteps, or the cpu profile's from scratch.
  uint64_t seed = 0;                       ///< a development seed: collection seed, training seed + 1, trials seed + 2.
  bool from_scratch = false;               ///< train from nothing even when a shipped model exists.
  std::string sensor = "structured-light";
  /// The grid; none: the shipped model's when fine-tuning, else the default. A grid other than
  /// the shipped model's needs from_scratch.
  std::optional<geometry::WorkspaceConfig> workspace;
};

inline constexpr int kFineTuneSequences = 30, kScratchSequences = 100;
inline constexpr int kFineTuneSteps = 100;
inline constexpr double kFineTuneLearningRate = 3e-4;

/// What a demo will do, every choice resolved.
struct DemoSetup {
  bool fine_tune = false;
  std::filesystem::path shipped;  ///< the shipped model it starts from (empty from scratch).
  geometry::WorkspaceConfig workspace;
  sim::SimCameraOptions camera;
  collect::CollectorOptions collection;
  nn::TrainConfig training;
  eval::RunOptions trials;
  std::filesystem::path scene, data, model, pictures;  ///< OUT/scene, OUT/data, OUT/model, OUT/assembly.
};
/// The demo's choices for `kit`: it fine-tunes when a shipped model DataDir()/models/KIT exists
/// and from_scratch is off; then the collection, the training and the trials.
/// @throws InputError on a grid the shipped model was not trained on, or a bad sensor.
DemoSetup PlanDemo(const kits::KitModel& kit, const DemoOptions& options);

struct DemoResult {
  collect::CollectionStats collection;
  nn::TrainResult training;
  eval::TrialReport full, paper, oracle, random;
};

/// Progress: a stage starts ("collect", "train", "trials full", "trials paper"; total units),
/// and units of it are done (with the success rate so far for trials).
struct DemoProgress {
  std::function<void(const std::string& stage, int total)> start;
  std::function<void(int done, double rate)> update;
  std::function<void()> finish;
  std::function<void(const collect::CollectionStats&)> collected;  ///< after collection.
};

/// Runs the demo as planned: OUT/scene (a preview of the cell), OUT/data, OUT/model and the
/// pictures of the first trial's plans in OUT/assembly; the demo's own folders are replaced.
DemoResult RunDemo(const kits::KitModel& kit, const DemoSetup& setup, const DemoProgress& progress = {});

}  // namespace form2fit::learn
