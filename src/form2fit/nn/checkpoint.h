#pragma once
/// The resumable state of an unfinished training (MODEL/checkpoint/state.json, docs/NETWORKS.md):
/// which options it was started with, which networks are finished, where the current one stands
/// and its log. Written atomically after every checkpoint; the weight files it names are written
/// before it. No libtorch here: the trainer writes and reads the weights.

#include <filesystem>
#include <optional>
#include <string>
#include <vector>

#include "form2fit/common/json.h"

namespace form2fit::nn {

inline constexpr const char* kCheckpointFormat = "form2fit-checkpoint";

/// One validation row of the training log (train_log.csv, model.json's per-net "valid").
struct LogRow {
  std::string net;
  int step = 0;
  double train_loss = 0;
  double seconds = 0;  ///< training time of the network up to this row.
  Json valid;          ///< the validation metrics (metric name -> number).
};

struct CheckpointState {
  // What a resumed run must repeat (as written by nn::ToJson of the options).
  Json network, train;
  std::vector<std::string> data;
  std::string init;
  Json normalisation;
  /// Finished networks: name -> their model.json per_net entry.
  Json finished = Json::object();
  std::vector<LogRow> log;
  /// The network in progress, its steps done, its weights and Adam state (files in the
  /// checkpoint folder) and its training time so far; none between networks.
  std::optional<std::string> current;
  int step = 0;
  std::optional<std::string> weights, optimizer;
  double seconds = 0;

  Json ToJson() const;
  /// @throws InputError "PATH: FIELD: ..." on another format or a missing or mistyped field.
  static CheckpointState FromJson(const Json& json, const std::string& where);
  /// Reads and checks `path`; its options must equal these (else "PATH: network: differs ...").
  static CheckpointState Resume(const std::filesystem::path& path, const Json& network, const Json& train,
                                const std::vector<std::string>& data);
};

Json ToJson(const LogRow& row);

}  // namespace form2fit::nn
