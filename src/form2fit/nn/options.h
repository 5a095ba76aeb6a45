#pragma once
/// Sizes and settings of the three networks, their losses and their training, with the two
/// profiles of DESIGN.md: `paper` (the original sizes, for a GPU) and `cpu` (measured choices for a
/// 2-core machine, docs/NETWORKS.md). Everything here is plain data with JSON round trips, so a
/// model directory records exactly what it was built with. No libtorch in this header.

#include <string>
#include <vector>

#include "form2fit/common/json.h"

namespace form2fit::nn {

/// Shape of the fully convolutional backbone shared by all three networks.
struct NetworkOptions {
  std::string profile = "paper";
  int downsample = 1;       ///< heightmap cells per network pixel (1: the 2 mm grid; 2: 4 mm).
  int base_channels = 64;   ///< width of the first stage; the stages are 1,2,4,8,4,2,1 times it.
  int descriptor_dim = 64;  ///< matching descriptor length d.
  int dilation = 1;         ///< dilation of the three middle residual blocks (the paper adds it).
  int rotations = 20;       ///< kit rotations of the matching stream (multiples of 360/rotations).
  bool channels_last = true;  ///< NHWC layout: oneDNN's fast convolutions on CPU (docs/NETWORKS.md).
  /// Skip connections from the encoder to the decoder at the two finer resolutions (a 1x1
  /// convolution of the stem's and of the first block's features added to the upsampled decoder
  /// features there, both initialised to zero), so that the outputs see detail finer than the
  /// bottleneck's quarter resolution (16 mm at the cpu profile). Zero-initialised, a network
  /// grown from one without them computes the same at first (GrowFrom). false: the original
  /// backbone, what model.json files without the field mean.
  bool skip_connections = false;
  /// The matching network sees the heightmap's own cells, not only their `downsample` x
  /// `downsample` means: a learned input layer (FcnImpl::fine_stem: a convolution of stride
  /// `downsample` over 2 x `downsample` cells to kFineChannels channels, then ReLU) adds detail
  /// channels to the means the network takes otherwise, at the same network pixel, so that
  /// features one or two heightmap cells wide (a cap, a bevel) reach the descriptors without
  /// paying for the finer pixel in every layer. The stem's weights on the new channels start at
  /// zero: a network grown from one without them computes the same at first (GrowFrom). Needs an
  /// even downsample (the cpu profile's 2); the suction and place networks ignore it. false:
  /// what model.json files without the field mean.
  bool fine_input = false;
};

/// The per-pixel losses.
struct LossOptions {
  double positive_radius = 1.0;   ///< suction/place positives: network pixels within this of a label.
  int negatives_per_positive = 4; ///< suction/place negatives sampled per positive.
  int min_negatives = 64;         ///< ... and at least this many per image (full-kit place images).
  double margin = 2.0;            ///< contrastive margin M on the descriptor L2 distance.
  int matches = 256;              ///< matches sampled per matching pair.
  int non_matches = 1024;         ///< non-matches sampled per pair, split over the kinds below.
  double non_match_weight = 1.0;  ///< weight of the non-match term.
  bool hard_negatives = true;     ///< average the non-match term over violating pairs only.
  int rotations_per_sample = 20;  ///< kit rotations forwarded per training pair (true one included).
  /// Flip non-matches per pair, on top of `non_matches`: the object pixel against the kit pixel
  /// where it lands when the object sits in its hole turned half a turn (the partner reflected
  /// through the hole's centre), in the half-turned kit image. This is the planner's flipped
  /// candidate exactly, the commonest failure on near-symmetric objects. It assumes the objects
  /// are not symmetric under a half turn (true of every training kit: their flips are failures).
  /// Both profiles use 512; 0 (none) is what model.json files written before 2026-12-16 mean.
  int flip_non_matches = 0;
  /// The placement cross-entropy (the planner's own decision as a loss, as Transporter trains it):
  /// the object's descriptors at its pixels within `placement_radius` network pixels of an anchor
  /// (a random correspondence's object end) are slid over every forwarded kit image; each cell
  /// (rotation, centre) scores minus their mean squared distance there over
  /// `placement_temperature`; the loss is the cross-entropy of a softmax over all cells against
  /// the anchor's partner at the true rotation, `placement_anchors` per pair, weighted by
  /// `placement_weight`. The object's pixels are taken on a grid of `placement_stride` around the
  /// anchor (a dilated convolution; the planner's object patch uses the same grid), weighted by
  /// (0: off, what model.json files written before 2026-12-18 mean).
  double placement_weight = 0;
  int placement_radius = 10;
  int placement_stride = 2;
  int placement_anchors = 2;
  double placement_temperature = 0.25;
  /// The placement cross-entropy between turn bins: the rotations either side of the true one are
  /// forwarded too (after it and its half turn; `rotations_per_sample` >= 4), and the target is
  /// shared between the anchor's partner at the true rotation and at the neighbouring rotation
  /// on the side of the step's continuous turn, in proportion to how near the turn lies to each
  /// (a triangle over bins: a turn 0.3 bins past k weighs k 0.7 and k + 1 0.3). The planner's
  /// one-bin misses are these neighbours, which random rotations rarely forward, and its sub-bin
  /// parabola reads their distances. The true partner at a neighbouring rotation is then no
  /// contrastive non-match. false: what model.json files written before 2026-12-19 mean.
  bool neighbour_turns = false;
  /// Mined non-matches (the loss where the planner fails): at each placement anchor, the
  /// `mined_winners` cells of least placement score away from the truth (WrongWinners: the
  /// planner's own wrong choices among the forwarded kit images, the first of them its choice
  /// when it would choose wrong) give their object-patch pixel pairs as contrastive non-matches,
  /// those within kNonMatchSeparation of a true partner left out. 0: off, what model.json files
  /// written before 2026-12-22 mean.
  int mined_winners = 0;
};
/// The most mined winners an anchor may ask for (LossOptions::mined_winners).
inline constexpr int kMaxMinedWinners = 64;

/// The training run.
struct TrainOptions {
  std::string profile = "cpu";
  std::vector<std::string> nets = {"suction", "place", "matching"};
  int steps = 0;                  ///< optimiser steps per network (0: the profile's default).
  int matching_steps = 0;         ///< the matching network's steps, when > 0 (else `steps`).
  int batch = 4;                  ///< images per suction/place step; pairs per matching step.
  double learning_rate = 1e-3;
  /// How the learning rate moves over a network's steps (LearningRateAt): "constant", or
  /// "cosine" (from learning_rate at the first step down a half cosine towards zero at the last,
  /// so that a long run ends on small steps instead of batch-4 noise). "constant" is what
  /// model.json files without the field mean.
  std::string lr_schedule = "constant";
  double weight_decay = 1e-5;
  int valid_every = 0;            ///< validate every N steps (0: 10 times per network).
  int valid_samples = 60;         ///< at most this many held-out images or pairs per validation.
  int checkpoint_every = 50;      ///< steps between atomic checkpoints.
  double augment_max_angle_deg = 180;  ///< kit-half rotation drawn uniformly in +-this.
  double augment_max_shift_mm = 20;    ///< ... and shift in +-this along rows and columns.
  unsigned long long seed = 1;
  std::string device = "cpu";
  int threads = 0;                ///< libtorch threads (0: all cores).
  /// Each training sample of a step from a dataset drawn uniformly first (`--balance-kits`), so
  /// that with several kits' data every kit is seen as often, whatever its number of steps; off:
  /// uniformly over all samples.
  bool balance_kits = false;
  /// The matching network's step on a canvas as small as its kits allow: each object half cut to
  /// the kit window's size about its object (CropObjectWindow), and the kit windows as wide as any
  /// turn of the kit needs (FindKitWindow's `tight`) instead of the diagonal of the turned kit's
  /// bounding box; the kit images are padded to the canvas, so the whole half made every image
  /// of the step the half's size. The same losses on a fruits canvas of 94 x 94 pixels instead of
  /// 180 x 124 (docs/NETWORKS.md, "The training canvas").
  /// Validation and planning see what they saw before. false (`--no-tight-canvas`): what
  /// model.json files without the field mean.
  bool tight_canvas = true;
  /// The turned kit image gets the shadows its new pose would have (`--recast-shadows`): a
  /// triangulating sensor darkens the floor beside the walls on its projector's side, and a kit
  /// collected at one pose shows those shadows on the same sides of its holes in every image,
  /// turned with the kit by the augmentation; in a trial the kit lies at any yaw and the shadows
  /// fall on other sides (a deodorant hole's end, when the hole points at the projector). With
  /// this, the cells the capturing sensor's second viewpoint cannot see in the turned image
  /// (RecastShadows) read what the heightmap reads where nothing was seen. Needs datasets whose
  /// manifest records a sensor with a baseline; others are turned as before. Both profiles
  /// turn it on (ProfileTrainOptions); false: what model.json files without the field mean.
  bool recast_shadows = false;
  LossOptions loss;
};

/// Per-channel input statistics (gray in [0, 1], height in metres), from the training images.
struct Normalisation {
  double gray_mean = 0, gray_std = 1, height_mean = 0, height_std = 1;
};

/// The schedules TrainOptions::lr_schedule may name.
inline const std::vector<std::string> kLearningRateSchedules = {"constant", "cosine"};
/// The learning rate of 0-based `step` of `steps` under o.lr_schedule: constant, or
/// learning_rate * (1 + cos(pi * step / steps)) / 2.
/// @throws InputError "--lr-schedule: ..." for an unknown schedule.
double LearningRateAt(const TrainOptions& o, int step, int steps);

/// The network options of a profile. @throws InputError "--profile: ..." for an unknown name.
NetworkOptions ProfileNetworkOptions(const std::string& profile);
/// Training defaults of a profile (steps, batch, loss sampling).
TrainOptions ProfileTrainOptions(const std::string& profile);

Json ToJson(const NetworkOptions& o);
Json ToJson(const LossOptions& o);
Json ToJson(const TrainOptions& o);
Json ToJson(const Normalisation& n);
/// Readers: every field required and checked, errors as "FILE: FIELD: ...".
NetworkOptions NetworkOptionsFromJson(const JsonField& f);
LossOptions LossOptionsFromJson(const JsonField& f);
Normalisation NormalisationFromJson(const JsonField& f);

/// The angle of kit rotation `index` (radians, counter-clockwise in (col, row)), and the index
/// nearest to a turn `theta` (any real angle), modulo `rotations`.
double RotationAngle(int index, int rotations);
int NearestRotation(double theta, int rotations);
/// How far a turn lies past its nearest rotation, in bins (-0.5 to 0.5: theta's continuous index
/// minus NearestRotation's).
double TurnPastBin(double theta, int rotations);

}  // namespace form2fit::nn
