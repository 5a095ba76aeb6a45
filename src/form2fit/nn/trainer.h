#pragma once
/// Training of the three networks from disassembly datasets (`form2fit train`): the paper's
/// augmentation, the losses of losses.h, validation on the held-out split, atomic checkpoints and
/// resume, a CSV log, and a model directory (model.h) at the end. No libtorch in this header.

#include <filesystem>
#include <functional>
#include <string>
#include <vector>

#include "form2fit/common/json.h"
#include "form2fit/common/random.h"
#include "form2fit/nn/options.h"
#include "form2fit/nn/ranks.h"

namespace form2fit::nn {

struct TrainConfig {
  std::vector<std::filesystem::path> data;  ///< dataset directories (one or more kits).
  std::filesystem::path out;                ///< the model directory.
  TrainOptions train;
  NetworkOptions network;
  bool resume = false;     ///< continue the checkpoint in `out`.
  /// Fine-tune: start every network from this model directory's weights (and use its
  /// normalisation); its network options must equal `network`. Empty: from scratch.
  std::filesystem::path init;
  bool progress = true;    ///< progress bar / lines on stderr.
  /// Data-parallel training (docs/NETWORKS.md, "Data-parallel training"): this process's rank of
  /// `ranks.world_size`. Every rank runs Train with the same options; the global batch is
  /// train.batch x world_size, each rank computing its share of every step; rank 0 alone writes
  /// the model directory, which every rank must see (a shared file system) for --resume.
  RankEnv ranks;
  /// Seconds any collective (the rendezvous included) may wait for the other ranks before the run
  /// stops with an error naming the rank: a rank that died or hangs never hangs the others.
  double rank_timeout_s = 300;
  /// Data-parallel batch normalisation: true (`--batch-norm sync`), every rank normalises with the
  /// statistics of the whole global batch, so the model does not depend on the number of ranks;
  /// false (`local`), each rank with its own share's, as DistributedDataParallel does by default:
  /// no collective per normalisation (about 40 per step), at the price of noisier statistics
  /// and a model that depends on how the batch was split.
  bool sync_batch_norm = true;
  int abort_after_steps = -1;  ///< tests: stop like a killed run after this many optimiser steps.
  /// A budget: asked at every checkpoint step (network name, steps done); true ends that network
  /// there as if its steps were those (model.json: per_net.NAME.steps, stopped_early). Empty: never.
  std::function<bool(const std::string& net, int done)> stop_early;
  /// Asked before every optimiser step; true stops training by throwing form2fit::Cancelled, as a
  /// kill would (rerun with `resume`: it continues from the last checkpoint). Empty: never.
  std::function<bool()> cancelled;
  /// Called after every optimiser step: network, steps done, steps in all, the step's loss.
  std::function<void(const std::string& net, int done, int steps, double loss)> on_step;
};

/// Thrown by Train when abort_after_steps is reached (the stand-in for a kill in tests).
struct TrainingAborted : std::runtime_error {
  using std::runtime_error::runtime_error;
};

/// One network of a trained model, as model.json's training.per_net records it.
struct NetTraining {
  std::string net;
  int steps = 0;
  double seconds = 0;       ///< training time in this model's run (0 when carried over).
  double images_per_s = 0;  ///< 0 when not recorded.
  Json valid;               ///< validation metrics: name -> number (null where none).
  bool stopped_early = false;
  std::string from_init;    ///< the model it was carried over from unchanged, or empty.
};

/// What Train did, typed; `model` is the model.json it wrote.
struct TrainResult {
  std::vector<NetTraining> nets;  ///< in model.json's order.
  double seconds = 0;
  Json model;
  /// From a model.json's "training" (a model written earlier). @throws InputError naming
  /// `where` on a missing "training" or "per_net".
  static TrainResult FromModelJson(const Json& model, const std::string& where);
};

/// Trains the networks of `config.train.nets` in turn (suction, place, matching) and writes the
/// model directory. Steps are seeded by (seed, network, step), so a
/// resumed run continues exactly where the checkpoint left it.
/// @throws InputError on bad data, options, an existing model without --resume, or a checkpoint
/// that does not match the options.
TrainResult Train(const TrainConfig& config);

/// The kit rotations a matching step forwards for one pair, `count` of the `rotations`: the true
/// one first, then its half turn, then with `neighbours` (LossOptions::neighbour_turns) the one
/// before and the one after it, then distinct random others; never one twice.
std::vector<int> ForwardedRotations(int truth, int rotations, int count, bool neighbours, Rng& rng);

/// Validation metrics of a model directory on a dataset's split ("valid" or "test"): what Train
/// reports at its end, recomputed (docs/NETWORKS.md).
Json EvaluateModel(const std::filesystem::path& model, const std::vector<std::filesystem::path>& data, const std::string& split,
                   int max_samples);

}  // namespace form2fit::nn
