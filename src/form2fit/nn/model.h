#pragma once
/// A trained model directory and inference with it, without libtorch in the interface (the
/// planner, the collector and the CLI include this).
///
/// MODEL/model.json    format "form2fit-model", version, network options, normalisation, the
///                     networks present, and the training summary (data, steps, validation
///                     metrics, time, commit; docs/NETWORKS.md)
/// MODEL/suction.pt, place.pt, matching.pt       weights (libtorch archives)
/// MODEL/train_log.csv                           losses and validation metrics during training
/// MODEL/checkpoint/                             the resumable state of an unfinished training

#include <filesystem>
#include <memory>
#include <string>
#include <vector>

#include <Eigen/Core>
#include <opencv2/core.hpp>

#include "form2fit/common/json.h"
#include "form2fit/geometry/workspace.h"
#include "form2fit/nn/inputs.h"
#include "form2fit/nn/options.h"
#include "form2fit/perception/heightmap.h"

namespace form2fit::nn {

inline constexpr int kModelVersion = 1;

struct ModelInfo {
  NetworkOptions network;
  /// The heightmap grid the model was trained on (model.json "workspace", from its data); a model
  /// written before models recorded it has the default grid, on which all of those were trained.
  /// Plans and evaluations with the model run on this grid.
  geometry::WorkspaceConfig workspace;
  Normalisation normalisation;
  std::vector<std::string> nets;  ///< trained networks present in the directory.
  Json json;                      ///< the whole model.json.
};

/// Reads and checks MODEL/model.json. @throws InputError "MODEL/model.json: FIELD: ...".
ModelInfo ReadModelInfo(const std::filesystem::path& dir);

/// Per-pixel descriptors of one image: rows x cols x dim floats, row-major, dim fastest.
struct DescriptorMap {
  int rows = 0, cols = 0, dim = 0;
  std::vector<float> data;
  const float* at(int r, int c) const { return data.data() + (static_cast<size_t>(r) * cols + c) * dim; }
};

/// The kit stream: the kit window (inputs.h) and its descriptors at each rotation (index k: the
/// window turned by RotationAngle(k) about its centre).
struct KitDescriptorSet {
  KitWindow window;
  std::vector<DescriptorMap> rotations;
};

/// `dir_or_name` itself when it is a folder; otherwise, for a bare name ("fruits") of a shipped
/// model, its folder in the data folder (DataDir()/models/NAME, common/data_dir.h). Anything
/// else comes back unchanged, for the loader's own "no such file" message.
std::filesystem::path ResolveModelDir(const std::filesystem::path& dir_or_name);

class Model {
 public:
  /// Loads every network listed in model.json (`dir` through ResolveModelDir). @throws InputError naming the file on a missing,
  /// corrupt or mismatched file, or "--device: ..." when CUDA is asked for and not available.
  static Model Load(const std::filesystem::path& dir, const std::string& device = "cpu");
  Model(Model&&) noexcept;
  Model& operator=(Model&&) noexcept;
  ~Model();

  const ModelInfo& info() const;
  bool Has(const std::string& net) const;
  /// Suction logits (CV_32FC1, network resolution) of a half heightmap (kit or object half).
  /// @throws InputError if the network is absent or the heightmap does not fit (inputs.h).
  cv::Mat SuctionLogits(const perception::Heightmap& half) const;
  /// Place logits of a kit half.
  cv::Mat PlaceLogits(const perception::Heightmap& kit_half) const;
  /// Descriptors of an object half, and of a kit half's window turned by each of the options'
  /// rotations (as networks.h RotateImages).
  DescriptorMap ObjectDescriptors(const perception::Heightmap& object_half) const;
  KitDescriptorSet KitDescriptors(const perception::Heightmap& kit_half) const;

  /// The paper's online update during collection: one Adam step of the suction network on a
  /// kit half with the attempts just made (half-grid (row, col): sealed = positive, failed =
  /// negative), plus random negatives on cells no higher than `table_height` metres (nothing
  /// there to pick). Deterministic for a seed. Returns the loss.
  double UpdateSuction(const perception::Heightmap& kit_half, const std::vector<Eigen::Vector2d>& positives,
                       const std::vector<Eigen::Vector2d>& negatives, double learning_rate, double table_height, uint64_t seed);
  /// Writes the model to DIR (weights first, model.json last, each atomically), with
  /// "online_updates" counting UpdateSuction steps.
  void Save(const std::filesystem::path& dir) const;

 private:
  struct Impl;
  explicit Model(std::unique_ptr<Impl> impl);
  std::unique_ptr<Impl> impl_;
};

/// How far two models' weights lie apart (`form2fit model diff`): per network both have, over
/// its parameters, "relative_l2" (||a - b|| / ||a||), "max_abs", and "share_differing" (the
/// share of parameter values with |a - b| > 1e-5 max(|a|, |b|, 1e-3)), and over its buffers
/// (batch-norm statistics) "buffers_max_rel". Networks only one has are listed in "only_in".
/// @throws InputError as Model::Load, or when the two have different network options.
Json CompareModels(const std::filesystem::path& a, const std::filesystem::path& b);

/// Sets libtorch's intra-op threads for everything that follows (process-wide): `threads` > 0
/// exactly, 0 = InferenceThreads() (common/threads.h: OMP_NUM_THREADS when set, else every core;
/// libtorch's own default may use fewer: docs/BENCHMARKS.md). Returns the number now in use.
int SetThreads(int threads = 0);

}  // namespace form2fit::nn
