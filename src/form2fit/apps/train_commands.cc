#include <unistd.h>

#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <iostream>
#include <memory>
#include <thread>

#include <fmt/format.h>

#include "form2fit/apps/commands.h"
#include "form2fit/apps/local_ranks.h"
#include "form2fit/common/error.h"
#include "form2fit/common/strings.h"
#include "form2fit/nn/model.h"
#include "form2fit/nn/options.h"
#include "form2fit/nn/ranks.h"
#include "form2fit/nn/trainer.h"

namespace form2fit::apps {
namespace {

struct TrainFlags {
  std::string init;
  std::string data, out, profile = "cpu", nets = "suction,place,matching", device = "cpu";
  int steps = 0, matching_steps = 0, batch = 0, threads = 0, valid_every = 0, checkpoint_every = 0, flip_non_matches = -1, mined_winners = 0;
  double placement_weight = -1;
  int placement_radius = -1, placement_stride = 0, placement_anchors = 0;
  double placement_temperature = 0;
  int rotations_per_sample = 0;
  bool neighbour_turns = false;
  CLI::Option* neighbour_turns_flag = nullptr;  // given on the command line: else the profile's
  CLI::Option* mined_winners_option = nullptr;  // likewise
  unsigned long long seed = 1;
  double learning_rate = 0;
  std::string lr_schedule = "constant";
  bool skip_connections = false;
  bool fine_input = false;
  bool resume = false, json = false, balance_kits = false, whole_canvas = false;
  bool recast_shadows = false;
  CLI::Option* recast_shadows_flag = nullptr;  // given on the command line: else the profile's
  int nprocs = 0;
  double rank_timeout_s = 300;
  std::string batch_norm = "sync";
  // model check
  std::string model, split = "valid", other_model;
  int max_samples = 200;
};

std::vector<std::filesystem::path> DataDirs(const std::string& list) {
  std::vector<std::filesystem::path> dirs;
  for (const auto& d : SplitCommaList(list)) dirs.emplace_back(d);
  if (dirs.empty()) throw InputError("--data: no dataset given");
  return dirs;
}

void PrintMetrics(const std::vector<nn::NetTraining>& nets) {
  for (const nn::NetTraining& n : nets) {
    std::string line = fmt::format("  {:<9}", n.net);
    for (const auto& [k, x] : n.valid.items())
      if (x.is_number_float()) line += fmt::format(" {} {:.3f}", k, x.get<double>());
      else if (x.is_null()) line += fmt::format(" {} -", k);
    if (!n.from_init.empty()) line += fmt::format("  (unchanged from {})", n.from_init);
    else if (n.images_per_s > 0) line += fmt::format("  ({:.0f} s, {:.1f} img/s)", n.seconds, n.images_per_s);
    fmt::print("{}\n", line);
  }
}

/// Tests of the data-parallel run's failure handling (scripts/distributed_test.sh) set
/// FORM2FIT_TEST_RANK_FAULT=RANK:STEP:exit|hang: that rank ends abruptly, or stops answering, after
/// its optimiser step STEP. Nothing else reads it.
void InstallTestFault(nn::TrainConfig& cfg) {
  const char* spec = std::getenv("FORM2FIT_TEST_RANK_FAULT");
  if (!spec) return;
  int rank = -1, at = -1;
  char what[8] = {};
  if (std::sscanf(spec, "%d:%d:%7s", &rank, &at, what) != 3 || (std::string(what) != "exit" && std::string(what) != "hang"))
    throw InputError(fmt::format("FORM2FIT_TEST_RANK_FAULT: expected RANK:STEP:exit|hang, got \"{}\"", spec));
  if (rank != cfg.ranks.rank) return;
  const bool hang = std::string(what) == "hang";
  cfg.on_step = [at, hang](const std::string&, int done, int, double) {
    if (done != at) return;
    if (!hang) ::_exit(3);
    for (;;) std::this_thread::sleep_for(std::chrono::hours(1));
  };
}

void TrainCommand(const TrainFlags& f) {
  if (f.nprocs > 1) {  // the launcher: the ranks do the work
    RunLocalRanks(f.nprocs);
    return;
  }
  nn::TrainConfig cfg;
  cfg.ranks = nn::RankEnvFromEnvironment();
  cfg.rank_timeout_s = f.rank_timeout_s;
  cfg.sync_batch_norm = f.batch_norm == "sync";
  cfg.progress = cfg.ranks.rank == 0;
  cfg.data = DataDirs(f.data);
  cfg.out = f.out;
  cfg.network = nn::ProfileNetworkOptions(f.profile);
  cfg.train = nn::ProfileTrainOptions(f.profile);
  cfg.train.nets = SplitCommaList(f.nets);
  if (f.steps > 0) cfg.train.steps = f.steps;
  cfg.train.matching_steps = f.matching_steps;
  if (f.batch > 0) cfg.train.batch = f.batch;
  if (f.learning_rate > 0) cfg.train.learning_rate = f.learning_rate;
  cfg.train.lr_schedule = f.lr_schedule;
  if (f.skip_connections) cfg.network.skip_connections = true;
  if (f.fine_input) cfg.network.fine_input = true;
  if (f.valid_every > 0) cfg.train.valid_every = f.valid_every;
  if (f.checkpoint_every < 0) throw InputError(fmt::format("--checkpoint-every: must be >= 1, got {}", f.checkpoint_every));
  if (f.checkpoint_every > 0) cfg.train.checkpoint_every = f.checkpoint_every;
  cfg.train.seed = f.seed;
  cfg.train.device = f.device;
  cfg.train.threads = f.threads;
  if (f.flip_non_matches >= 0) cfg.train.loss.flip_non_matches = f.flip_non_matches;
  if (f.mined_winners_option && f.mined_winners_option->count() > 0) cfg.train.loss.mined_winners = f.mined_winners;
  cfg.train.balance_kits = f.balance_kits;
  if (f.whole_canvas) cfg.train.tight_canvas = false;
  if (f.recast_shadows_flag && f.recast_shadows_flag->count() > 0) cfg.train.recast_shadows = f.recast_shadows;
  if (f.placement_weight >= 0) cfg.train.loss.placement_weight = f.placement_weight;
  if (f.placement_radius >= 0) cfg.train.loss.placement_radius = f.placement_radius;
  if (f.placement_stride > 0) cfg.train.loss.placement_stride = f.placement_stride;
  if (f.placement_anchors > 0) cfg.train.loss.placement_anchors = f.placement_anchors;
  if (f.placement_temperature > 0) cfg.train.loss.placement_temperature = f.placement_temperature;
  if (f.rotations_per_sample > 0) cfg.train.loss.rotations_per_sample = f.rotations_per_sample;
  if (f.neighbour_turns_flag && f.neighbour_turns_flag->count() > 0) cfg.train.loss.neighbour_turns = f.neighbour_turns;
  cfg.resume = f.resume;
  cfg.init = f.init.empty() ? std::filesystem::path() : nn::ResolveModelDir(f.init);
  // A fine-tune keeps the skip connections and fine inputs its --init model has.
  if (!cfg.init.empty()) {
    const nn::NetworkOptions init = nn::ReadModelInfo(cfg.init).network;
    cfg.network.skip_connections = cfg.network.skip_connections || init.skip_connections;
    cfg.network.fine_input = cfg.network.fine_input || init.fine_input;
  }
  InstallTestFault(cfg);
  nn::TrainResult result;
  try {
    result = nn::Train(cfg);
  } catch (const std::exception& e) {
    const std::string who = fmt::format("rank {} of {}: ", cfg.ranks.rank, cfg.ranks.world_size);
    if (!cfg.ranks.distributed() || std::string(e.what()).rfind(who, 0) == 0) throw;
    // Every rank reports; the rank in front says whose line it is.
    throw std::runtime_error(who + e.what());
  }
  if (cfg.ranks.rank != 0) return;  // rank 0 reports for the run
  if (f.json) {
    std::cout << result.model.dump(2) << "\n";
    return;
  }
  fmt::print("wrote {} ({} profile, {:.0f} s{}); validation on the held-out split:\n", f.out, f.profile, result.seconds,
             cfg.ranks.distributed() ? fmt::format(", {} ranks, global batch {}", cfg.ranks.world_size, cfg.train.batch * cfg.ranks.world_size)
                                     : std::string());
  PrintMetrics(result.nets);
  fmt::print("  log: {}/train_log.csv\n", f.out);
}

void ModelCheckCommand(const TrainFlags& f) {
  const Json report = nn::EvaluateModel(f.model, DataDirs(f.data), f.split, f.max_samples);
  if (f.json) {
    std::cout << report.dump(2) << "\n";
    return;
  }
  fmt::print("{} on the {} split of {}:\n", f.model, f.split, f.data);
  std::vector<nn::NetTraining> nets;
  for (const char* n : {"suction", "place", "matching"})
    if (report.contains(n)) nets.push_back({n, 0, 0, 0, report[n], false, ""});
  PrintMetrics(nets);
}

void ModelDiffCommand(const TrainFlags& f) {
  const Json report = nn::CompareModels(f.model, f.other_model);
  if (f.json) {
    std::cout << report.dump(2) << "\n";
    return;
  }
  fmt::print("{} against {}:\n", report["b"].get<std::string>(), report["a"].get<std::string>());
  for (const auto& [net, m] : report["nets"].items())
    fmt::print("  {:<9} relative L2 {:.3g}  max |difference| {:.3g}  differing {:.2f}%  batch-norm statistics max relative {:.3g}\n", net,
               m["relative_l2"].get<double>(), m["max_abs"].get<double>(), 100 * m["share_differing"].get<double>(),
               m["buffers_max_rel"].get<double>());
  for (const auto& only : report["only_in"]) fmt::print("  only in {}\n", only.get<std::string>());
}

}  // namespace

void AddTrainCommands(CLI::App& app) {
  auto f = std::make_shared<TrainFlags>();
  CLI::App* train = app.add_subcommand("train", "Train the suction, place and matching networks on disassembly datasets");
  train->add_option("--data", f->data, "Dataset folder(s), comma-separated (one or more kits)")->required();
  train->add_option("--out", f->out, "Model directory to write")->required();
  train->add_option("--profile", f->profile, "Network sizes: cpu (2-core machines) or paper (GPU)")->capture_default_str();
  train->add_option("--steps", f->steps, "Optimiser steps per network (default: the profile's)");
  train->add_option("--matching-steps", f->matching_steps, "The matching network's optimiser steps (default: --steps)");
  train->add_option("--nets", f->nets, "Networks to train, comma-separated")->capture_default_str();
  train->add_option("--batch", f->batch, "Images (suction, place) or pairs (matching) per step (default: the profile's)");
  train->add_option("--lr", f->learning_rate, "Adam learning rate (default 1e-3)");
  train->add_option("--lr-schedule", f->lr_schedule,
                    "How the learning rate moves over each network's steps: constant, or cosine (a half cosine from --lr down to zero)")
      ->check(CLI::IsMember(nn::kLearningRateSchedules))
      ->capture_default_str();
  train->add_option("--valid-every", f->valid_every, "Validate every N steps (default: 10 times per network)");
  train->add_option("--checkpoint-every", f->checkpoint_every, "Write the resumable checkpoint every N steps (default 50): a kill loses at most N steps");
  train->add_option("--seed", f->seed, "Random seed (initialisation, sampling, augmentation)")->capture_default_str();
  train->add_option("--device", f->device, "cpu, or cuda with a CUDA libtorch")->capture_default_str();
  train->add_option("--threads", f->threads, "libtorch threads (default: all cores)");
  train->add_flag("--balance-kits", f->balance_kits, "With several datasets: draw each sample's dataset uniformly first, so every kit is seen as often");
  train->add_flag("--no-tight-canvas", f->whole_canvas,
                  "Matching: each step's images on the whole object half's canvas and the turned kits' bounding-box windows, as "
                  "before 2026-12-24 (default: the object half cut about the object, kit windows as wide as a turn needs: 3 times "
                  "faster)");
  f->recast_shadows_flag =
      train->add_flag("--recast-shadows,!--no-recast-shadows", f->recast_shadows,
                      "Augmentation: give each turned kit image the shadows its sensor's projector would cast at the new pose (datasets "
                      "whose sensor has a baseline, e.g. structured-light; default: on in both profiles)");
  train->add_option("--flip-non-matches", f->flip_non_matches,
                    "Matching: flip non-matches per pair (the object turned half a turn in its hole; default: the profile's)")
      ->check(CLI::Range(0, 100000));
  train->add_option("--placement-weight", f->placement_weight,
                    "Matching: weight of the placement cross-entropy (the object slid over every forwarded kit image; 0: off; default: "
                    "the profile's)")
      ->check(CLI::Range(0.0, 1e6));
  train->add_option("--placement-radius", f->placement_radius,
                    "Matching: the placement cross-entropy takes the object's pixels within this many network pixels of the anchor "
                    "(default: the profile's)")
      ->check(CLI::Range(0, 100));
  train->add_option("--placement-stride", f->placement_stride,
                    "Matching: the placement cross-entropy takes those pixels on a grid of this many network pixels (default: the profile's)")
      ->check(CLI::Range(1, 100));
  train->add_option("--placement-anchors", f->placement_anchors,
                    "Matching: anchors (object pixels whose partner is the target) of the placement cross-entropy per pair (default: "
                    "the profile's)")
      ->check(CLI::Range(1, 1000));
  train->add_option("--placement-temperature", f->placement_temperature,
                    "Matching: the placement cross-entropy's softmax temperature on mean squared descriptor distances (lower: "
                    "sharper; default: the profile's)")
      ->check(CLI::Range(1e-6, 1e6));
  train->add_option("--rotations-per-pair", f->rotations_per_sample,
                    "Matching: kit rotations forwarded per pair, the true one and its half turn included (default: the profile's)")
      ->check(CLI::Range(1, 20));
  f->neighbour_turns_flag = train->add_flag(
      "--neighbour-turns,!--no-neighbour-turns", f->neighbour_turns,
      "Matching: forward the bins either side of the true turn and share the placement target with the nearer one, by how far "
      "the turn lies between them (needs --rotations-per-pair >= 4; default: the profile's)");
  f->mined_winners_option = train->add_option("--mined-winners", f->mined_winners,
                    fmt::format("Matching: at each placement anchor, the planner's N best wrong cells (its own mistakes on the pair) "
                                "give their object-patch pixel pairs as non-matches (0 to {}; 0: off; default: the profile's)",
                                nn::kMaxMinedWinners));
  train->add_flag("--skip-connections", f->skip_connections,
                   "Networks with skip connections from the encoder at full and half resolution (zero at first: with --init, a model "
                   "without them grows into one that computes the same and then learns them)");
  train->add_flag("--fine-input", f->fine_input,
                  "Matching: the network also sees the heightmap's own cells through a learned stride-2 input layer (cpu profile; with "
                  "--init, a model without it grows into one that computes the same and then learns it)");
  train->add_option("--init", f->init, "Fine-tune: start from this model's weights (same profile): a model directory or a shipped model's name");
  train->add_flag("--resume", f->resume, "Continue the checkpoint in --out");
  train->add_option("--nprocs", f->nprocs,
                    "Data-parallel: start N ranks on this machine (as torchrun --standalone --nproc_per_node=N would); each computes "
                    "--batch of every step, the global batch is --batch x N. Under torchrun, leave it out: RANK, WORLD_SIZE, "
                    "MASTER_ADDR and MASTER_PORT are read")
      ->check(CLI::Range(1, 1024));
  train->add_option("--rank-timeout", f->rank_timeout_s,
                    "Data-parallel: seconds a rank waits for the others (the start included) before the run stops with an error")
      ->check(CLI::Range(0.1, 86400.0))
      ->capture_default_str();
  train->add_option("--batch-norm", f->batch_norm,
                    "Data-parallel: sync (statistics of the whole global batch: the same model whatever the number of ranks) or "
                    "local (each rank's own share's, as DistributedDataParallel by default: no collective per normalisation)")
      ->check(CLI::IsMember({"sync", "local"}))
      ->capture_default_str();
  train->add_flag("--json", f->json, "Print model.json");
  train->callback([f] { TrainCommand(*f); });

  CLI::App* model = app.add_subcommand("model", "Trained models");
  model->require_subcommand(1);
  CLI::App* check = model->add_subcommand("check", "Validation metrics of a model on a dataset split");
  check->add_option("MODEL", f->model, "Model directory")->required();
  check->add_option("--data", f->data, "Dataset folder(s), comma-separated")->required();
  check->add_option("--split", f->split, "train, valid or test")->capture_default_str();
  check->add_option("--max-samples", f->max_samples, "At most this many images or pairs per network")->capture_default_str();
  check->add_flag("--json", f->json, "Print JSON");
  check->callback([f] { ModelCheckCommand(*f); });
  CLI::App* diff = model->add_subcommand("diff", "How far two models' weights lie apart, per network (reproducibility checks)");
  diff->add_option("A", f->model, "Model directory (or a shipped model's name)")->required();
  diff->add_option("B", f->other_model, "Model directory to compare with A")->required();
  diff->add_flag("--json", f->json, "Print JSON");
  diff->callback([f] { ModelDiffCommand(*f); });
}

}  // namespace form2fit::apps
