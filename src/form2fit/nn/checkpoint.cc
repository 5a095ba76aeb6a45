#include "form2fit/nn/checkpoint.h"

#include <limits>

#include <fmt/format.h>

namespace form2fit::nn {
namespace {

Json OptionalJson(const std::optional<std::string>& s) { return s ? Json(*s) : Json(nullptr); }

std::optional<std::string> OptionalString(const JsonField& f) {
  if (f.json().is_null()) return std::nullopt;
  return f.String();
}

}  // namespace

Json ToJson(const LogRow& row) {
  return {{"net", row.net}, {"step", row.step}, {"train_loss", row.train_loss}, {"seconds", row.seconds}, {"valid", row.valid}};
}

Json CheckpointState::ToJson() const {
  Json rows = Json::array();
  for (const LogRow& r : log) rows.push_back(nn::ToJson(r));
  return {{"format", kCheckpointFormat},
          {"network", network},
          {"train", train},
          {"data", data},
          {"init", init},
          {"normalisation", normalisation},
          {"finished", finished},
          {"log", rows},
          {"current", OptionalJson(current)},
          {"step", step},
          {"weights", OptionalJson(weights)},
          {"optimizer", OptionalJson(optimizer)},
          {"seconds", seconds}};
}

CheckpointState CheckpointState::FromJson(const Json& json, const std::string& where) {
  const JsonField root(json, where, "");
  root.ExpectObject();
  if (root.At("format").String() != kCheckpointFormat) root.At("format").Fail(fmt::format("is not \"{}\"", kCheckpointFormat));
  CheckpointState s;
  s.network = root.At("network").json();
  s.train = root.At("train").json();
  const JsonField data = root.At("data");
  data.ExpectArray();
  for (size_t i = 0; i < data.size(); ++i) s.data.push_back(data.At(i).String());
  s.init = root.At("init").String();
  s.normalisation = root.At("normalisation").json();
  root.At("finished").ExpectObject();
  s.finished = root.At("finished").json();
  const JsonField log = root.At("log");
  log.ExpectArray();
  for (size_t i = 0; i < log.size(); ++i) {
    const JsonField r = log.At(i);
    // A loss that was not finite is written as null.
    const double loss = r.At("train_loss").json().is_null() ? std::numeric_limits<double>::quiet_NaN() : r.At("train_loss").Number();
    s.log.push_back({r.At("net").String(), r.At("step").Integer(), loss, r.At("seconds").Number(), r.At("valid").json()});
  }
  s.current = OptionalString(root.At("current"));
  s.step = root.At("step").Integer();
  if (s.step < 0) root.At("step").Fail(fmt::format("must be >= 0, got {}", s.step));
  s.weights = OptionalString(root.At("weights"));
  s.optimizer = OptionalString(root.At("optimizer"));
  if (s.current && (!s.weights || !s.optimizer))
    root.At("weights").Fail(fmt::format("names no file for the network in progress ({})", *s.current));
  s.seconds = root.At("seconds").Number();
  return s;
}

CheckpointState CheckpointState::Resume(const std::filesystem::path& path, const Json& network, const Json& train,
                                        const std::vector<std::string>& data) {
  const Json json = ReadJsonFile(path);
  CheckpointState s = FromJson(json, path.string());
  const JsonField root(json, path.string(), "");
  if (s.network != network) root.At("network").Fail("differs from this run's network options (profile and sizes)");
  if (s.train != train) root.At("train").Fail("differs from this run's training options");
  if (s.data != data) root.At("data").Fail("differs from this run's --data");
  return s;
}

}  // namespace form2fit::nn
