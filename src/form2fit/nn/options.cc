#include "form2fit/nn/options.h"

#include <algorithm>
#include <cmath>

#include <fmt/format.h>
#include <fmt/ranges.h>

#include "form2fit/common/error.h"

namespace form2fit::nn {

NetworkOptions ProfileNetworkOptions(const std::string& profile) {
  NetworkOptions o;
  o.profile = profile;
  if (profile == "paper") {
    o.downsample = 1;
    o.base_channels = 64;
    o.descriptor_dim = 64;
    o.dilation = 2;
  } else if (profile == "cpu") {
    // docs/NETWORKS.md: 4 mm pixels and a quarter of the channels, about 1/64 of the paper's
    // cost per image.
    o.downsample = 2;
    o.base_channels = 16;
    o.descriptor_dim = 16;
    o.dilation = 1;
  } else {
    throw InputError(fmt::format("--profile: unknown profile \"{}\" (cpu or paper)", profile));
  }
  return o;
}

TrainOptions ProfileTrainOptions(const std::string& profile) {
  ProfileNetworkOptions(profile);  // validates the name
  TrainOptions t;
  t.profile = profile;
  // Deodorants, fine-tuned 2000 matching and 600 place steps on the same data with and without:
  // tuning seeds 11-20, the paper's planner 1120 -> 1601 of 2000 placements (full planner, nine
  // seeds, 1347 -> 1501 of 1800); half turns where a hole points at the projector fall by half
  // (docs/RESULTS.md, issue 13, twenty-fourth step).
  t.recast_shadows = true;
  if (profile == "paper") {
    t.steps = 20000;
    t.batch = 4;
    t.loss.rotations_per_sample = 20;
    t.loss.flip_non_matches = 512;
    t.loss.placement_weight = 1;
    t.loss.placement_radius = 20;
    t.loss.placement_stride = 4;
    t.loss.neighbour_turns = true;
  } else {
    t.steps = 600;
    t.batch = 4;
    t.loss.rotations_per_sample = 4;
    t.loss.flip_non_matches = 512;  // black-floss: flips 13/20 -> 0/20 in closed loop (docs/RESULTS.md)
    t.loss.placement_weight = 1;
    // 20 network pixels (80 mm; the planner's object patch was 80 mm then, now 120) on a 16 mm grid, the cost of the old
    // 40 mm on an 8 mm grid: deodorants, the paper's planner, tuning seeds 11 / 12, 0.32 / 0.37
    // -> 0.44 / 0.46 against the same fine-tuning at 40 mm (docs/RESULTS.md).
    t.loss.placement_radius = 20;
    t.loss.placement_stride = 4;
    // The bins either side of the true turn, the target shared by the turn between them:
    // deodorants, the paper's planner, tuning seeds 11 / 12, 0.29 / 0.39 -> 0.42 / 0.46 against
    // the same fine-tuning without (docs/RESULTS.md, issue 13, eighth step).
    t.loss.neighbour_turns = true;
  }
  return t;
}

double LearningRateAt(const TrainOptions& o, int step, int steps) {
  if (o.lr_schedule == "constant") return o.learning_rate;
  if (o.lr_schedule == "cosine") return o.learning_rate * 0.5 * (1 + std::cos(M_PI * step / std::max(1, steps)));
  throw InputError(fmt::format("--lr-schedule: unknown schedule \"{}\" ({})", o.lr_schedule, fmt::join(kLearningRateSchedules, ", ")));
}

Json ToJson(const NetworkOptions& o) {
  return {{"profile", o.profile},         {"downsample", o.downsample}, {"base_channels", o.base_channels},
          {"descriptor_dim", o.descriptor_dim}, {"dilation", o.dilation},     {"rotations", o.rotations},
          {"channels_last", o.channels_last}, {"skip_connections", o.skip_connections},
          {"fine_input", o.fine_input}};
}

Json ToJson(const LossOptions& o) {
  return {{"positive_radius", o.positive_radius},
          {"negatives_per_positive", o.negatives_per_positive},
          {"min_negatives", o.min_negatives},
          {"margin", o.margin},
          {"matches", o.matches},
          {"non_matches", o.non_matches},
          {"non_match_weight", o.non_match_weight},
          {"hard_negatives", o.hard_negatives},
          {"rotations_per_sample", o.rotations_per_sample},
          {"flip_non_matches", o.flip_non_matches},
          {"placement_weight", o.placement_weight},
          {"placement_radius", o.placement_radius},
          {"placement_stride", o.placement_stride},
          {"placement_anchors", o.placement_anchors},
          {"placement_temperature", o.placement_temperature},
          {"neighbour_turns", o.neighbour_turns},
          {"mined_winners", o.mined_winners}};
}

Json ToJson(const TrainOptions& o) {
  return {{"profile", o.profile},
          {"nets", o.nets},
          {"steps", o.steps},
          {"matching_steps", o.matching_steps},
          {"batch", o.batch},
          {"learning_rate", o.learning_rate},
          {"lr_schedule", o.lr_schedule},
          {"weight_decay", o.weight_decay},
          {"valid_every", o.valid_every},
          {"valid_samples", o.valid_samples},
          {"checkpoint_every", o.checkpoint_every},
          {"augment_max_angle_deg", o.augment_max_angle_deg},
          {"augment_max_shift_mm", o.augment_max_shift_mm},
          {"seed", o.seed},
          {"device", o.device},
          {"threads", o.threads},
          {"balance_kits", o.balance_kits},
          {"tight_canvas", o.tight_canvas},
          {"recast_shadows", o.recast_shadows},
          {"loss", ToJson(o.loss)}};
}

Json ToJson(const Normalisation& n) {
  return {{"gray_mean", n.gray_mean}, {"gray_std", n.gray_std}, {"height_mean_m", n.height_mean}, {"height_std_m", n.height_std}};
}

NetworkOptions NetworkOptionsFromJson(const JsonField& f) {
  f.ExpectObject();
  NetworkOptions o;
  o.profile = f.At("profile").String();
  o.downsample = f.At("downsample").Integer();
  if (o.downsample < 1 || o.downsample > 8) f.At("downsample").Fail("must be 1 to 8");
  o.base_channels = f.At("base_channels").Integer();
  if (o.base_channels < 1 || o.base_channels > 1024) f.At("base_channels").Fail("must be 1 to 1024");
  o.descriptor_dim = f.At("descriptor_dim").Integer();
  if (o.descriptor_dim < 1 || o.descriptor_dim > 1024) f.At("descriptor_dim").Fail("must be 1 to 1024");
  o.dilation = f.At("dilation").Integer();
  if (o.dilation < 1 || o.dilation > 8) f.At("dilation").Fail("must be 1 to 8");
  o.rotations = f.At("rotations").Integer();
  if (o.rotations < 1 || o.rotations > 360) f.At("rotations").Fail("must be 1 to 360");
  o.channels_last = f.At("channels_last").Bool();
  o.skip_connections = f.Has("skip_connections") && f.At("skip_connections").Bool();
  o.fine_input = f.Has("fine_input") && f.At("fine_input").Bool();
  if (o.fine_input && (o.downsample < 2 || o.downsample % 2 != 0)) f.At("fine_input").Fail("needs an even downsample (2, 4, ...)");
  return o;
}

LossOptions LossOptionsFromJson(const JsonField& f) {
  f.ExpectObject();
  LossOptions o;
  o.positive_radius = f.At("positive_radius").NumberIn(0, 100);
  o.negatives_per_positive = f.At("negatives_per_positive").Integer();
  o.min_negatives = f.At("min_negatives").Integer();
  o.margin = f.At("margin").NumberIn(0, 1e6);
  o.matches = f.At("matches").Integer();
  o.non_matches = f.At("non_matches").Integer();
  o.non_match_weight = f.At("non_match_weight").NumberIn(0, 1e6);
  o.hard_negatives = f.At("hard_negatives").Bool();
  o.rotations_per_sample = f.At("rotations_per_sample").Integer();
  if (f.Has("flip_non_matches")) o.flip_non_matches = f.At("flip_non_matches").Integer();  // absent before 2026-12-16
  if (f.Has("placement_weight")) {  // absent before 2026-12-18
    o.placement_weight = f.At("placement_weight").NumberIn(0, 1e6);
    o.placement_radius = f.At("placement_radius").Integer();
    o.placement_stride = f.At("placement_stride").Integer();
    if (o.placement_radius < 0 || o.placement_stride < 1) f.At("placement_stride").Fail("placement_radius must be >= 0 and placement_stride >= 1");
    o.placement_anchors = f.At("placement_anchors").Integer();
    o.placement_temperature = f.At("placement_temperature").NumberIn(1e-6, 1e6);
  }
  if (f.Has("neighbour_turns")) o.neighbour_turns = f.At("neighbour_turns").Bool();  // absent before 2026-12-19
  if (f.Has("mined_winners")) {  // absent before 2026-12-22
    o.mined_winners = f.At("mined_winners").Integer();
    if (o.mined_winners < 0 || o.mined_winners > kMaxMinedWinners) f.At("mined_winners").Fail(fmt::format("must be 0 to {}", kMaxMinedWinners));
  }
  return o;
}

Normalisation NormalisationFromJson(const JsonField& f) {
  f.ExpectObject();
  Normalisation n;
  n.gray_mean = f.At("gray_mean").Number();
  n.gray_std = f.At("gray_std").NumberIn(1e-9, 1e9);
  n.height_mean = f.At("height_mean_m").Number();
  n.height_std = f.At("height_std_m").NumberIn(1e-12, 1e9);
  return n;
}

double RotationAngle(int index, int rotations) { return 2 * M_PI * index / rotations; }

int NearestRotation(double theta, int rotations) {
  const double step = 2 * M_PI / rotations;
  const long k = std::lround(theta / step);
  return static_cast<int>(((k % rotations) + rotations) % rotations);
}

double TurnPastBin(double theta, int rotations) {
  const double t = theta / (2 * M_PI / rotations);
  return t - std::round(t);
}

}  // namespace form2fit::nn
