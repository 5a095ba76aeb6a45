#include "form2fit/learn/learn.h"

#include <chrono>

#include <fmt/format.h>

#include "form2fit/collect/collector.h"
#include "form2fit/common/error.h"
#include "form2fit/common/version.h"
#include "form2fit/eval/runner.h"
#include "form2fit/nn/model.h"
#include "form2fit/nn/options.h"
#include "form2fit/nn/trainer.h"
#include "form2fit/planning/planner.h"

namespace form2fit::learn {
namespace fs = std::filesystem;

namespace {

using Clock = std::chrono::steady_clock;

/// Shares of the training budget (LearnOptions::minutes), by network.
double BudgetShare(const std::string& net) { return net == "suction" ? 0.15 : net == "place" ? 0.10 : 0.75; }

/// The options that decide the result; a rerun must repeat them.
Json RunKey(const std::string& kit_spec, const LearnOptions& o) {
  return {{"kit", kit_spec}, {"sequences", o.sequences}, {"seed", o.seed},     {"sensor", o.sensor},
          {"profile", o.profile}, {"steps", o.steps},   {"minutes", o.minutes}, {"eval_trials", o.eval_trials},
          {"workspace", geometry::ToJson(o.workspace)}};
}

void Validate(const LearnOptions& o) {
  if (o.sequences < 1) throw InputError(fmt::format("--sequences: must be >= 1, got {}", o.sequences));
  if (o.workers < 1) throw InputError(fmt::format("--workers: must be >= 1, got {}", o.workers));
  if (o.checkpoint_every < 1) throw InputError(fmt::format("checkpoint_every: must be >= 1, got {}", o.checkpoint_every));
  if (o.steps < 0) throw InputError(fmt::format("--steps: must be >= 0, got {}", o.steps));
  if (!(o.minutes >= 0)) throw InputError(fmt::format("--minutes: must be >= 0, got {}", o.minutes));
  if (o.eval_trials < 0) throw InputError(fmt::format("--eval-trials: must be >= 0, got {}", o.eval_trials));
  if (o.seed >= eval::kFirstTestSeed)
    throw InputError(fmt::format("--seed: {} is a test seed (>= {}); collection and training use development seeds", o.seed, eval::kFirstTestSeed));
}

}  // namespace

Json Learn(const kits::KitModel& kit, const std::string& kit_spec, const fs::path& out, const LearnOptions& o, const StageLog& log) {
  Validate(o);
  const auto start = Clock::now();
  auto minutes_used = [&] { return std::chrono::duration<double>(Clock::now() - start).count() / 60; };
  auto say = [&](const std::string& line) {
    if (log) log("learn: " + line);
  };
  const fs::path state_path = out / "learn.json";
  const Json key = RunKey(kit_spec, o);
  Json state;
  std::error_code ec;
  if (fs::exists(state_path, ec)) {
    state = ReadJsonFile(state_path);
    const JsonField file(state, state_path.string(), "");
    file.At("stages").ExpectObject();
    const JsonField options = file.At("options");
    options.ExpectObject();
    const Json& was = options.json();
    for (const auto& [field, value] : key.items())
      if (was.value(field, Json()) != value)
        throw InputError(fmt::format("{}: options.{}: this folder holds a run with {} (now {}); rerun with the same options or use another --out",
                                     state_path.string(), field, was.value(field, Json()).dump(), value.dump()));
    say(fmt::format("continuing the run in {}", out.string()));
  } else {
    if (fs::exists(out / "model.json", ec))
      throw InputError(fmt::format("{}: already holds a model that `learn` did not make; use another --out", out.string()));
    fs::create_directories(out, ec);
    if (ec) throw InputError(fmt::format("{}: cannot create the folder: {}", out.string(), ec.message()));
    state = {{"format", "form2fit-learn"}, {"version", 1}, {"options", key}, {"commit", BuildCommit()}, {"stages", Json::object()}};
    WriteJsonFile(state_path, state);
  }
  Json& stages = state["stages"];
  const perception::SensorProfile sensor = perception::LoadSensorProfile(o.sensor);

  // 1. Disassembly data.
  if (!stages.contains("collect")) {
    say(fmt::format("[1/3] collect: {} disassembly sequences of {} ({} sensor, {} workers) into {}", o.sequences, kit.name, sensor.name, o.workers,
                    (out / "data").string()));
    collect::CollectorOptions co;
    co.sequences = o.sequences;
    co.seed = o.seed;
    co.workers = o.workers;
    co.resume = true;  // a fresh folder starts; a killed collection continues
    co.workspace = o.workspace;
    co.camera.sensor = sensor;
    const collect::CollectionStats st = collect::Collect(kit, out / "data", co);
    stages["collect"] = st.ToJson();
    WriteJsonFile(state_path, state);
    say(fmt::format("[1/3] collect: done, {} steps ({} s)", st.steps, static_cast<int>(st.seconds)));
  }

  // 2. The three networks.
  if (!stages.contains("train")) {
    nn::TrainConfig cfg;
    cfg.data = {out / "data"};
    cfg.out = out;
    cfg.network = nn::ProfileNetworkOptions(o.profile);
    cfg.train = nn::ProfileTrainOptions(o.profile);
    if (o.steps > 0) cfg.train.steps = o.steps;
    if (o.minutes > 0 && o.steps == 0) cfg.train.matching_steps = kBudgetMatchingStepsFactor * cfg.train.steps;
    cfg.train.seed = o.seed;
    cfg.train.threads = o.threads;
    cfg.train.checkpoint_every = o.checkpoint_every;
    cfg.progress = o.progress;
    cfg.resume = fs::exists(out / "checkpoint" / "state.json", ec);
    cfg.abort_after_steps = o.abort_after_train_steps;
    if (o.minutes > 0) {
      // Each network's share of what is left of the budget when training starts (or resumes).
      const double evaluation = o.eval_trials * 2 * kEvalMinutesPerTrial;
      const double left = std::max(0.0, o.minutes - minutes_used() - evaluation);
      const auto train_start = Clock::now();
      cfg.stop_early = [left, train_start](const std::string& net, int) {
        // A network ends once training has used its share and the shares of those before it.
        double share_end = 0;
        for (const char* n : {"suction", "place", "matching"}) {
          share_end += BudgetShare(n) * left;
          if (net == n) break;
        }
        return std::chrono::duration<double>(Clock::now() - train_start).count() / 60 > share_end;
      };
    }
    say(fmt::format("[2/3] train: suction, place and matching networks ({} profile{}{}){}", o.profile,
                    o.steps > 0 ? fmt::format(", {} steps each", o.steps) : "",
                    cfg.train.matching_steps > 0 ? fmt::format(", matching until the budget ends ({} steps at most)", cfg.train.matching_steps) : "",
                    cfg.resume ? ", from the checkpoint" : ""));
    // A run killed after training wrote the model but before learn.json recorded it: the model
    // stands (Train removes its checkpoint once the model is written).
    const bool trained = fs::exists(out / "model.json", ec) && !cfg.resume;
    const nn::TrainResult trained_model =
        trained ? nn::TrainResult::FromModelJson(ReadJsonFile(out / "model.json"), (out / "model.json").string()) : nn::Train(cfg);
    Json summary = {{"seconds", trained_model.seconds}, {"per_net", Json::object()}};
    for (const nn::NetTraining& n : trained_model.nets)
      summary["per_net"][n.net] = {{"steps", n.steps}, {"seconds", n.seconds}, {"stopped_early", n.stopped_early}};
    stages["train"] = summary;
    WriteJsonFile(state_path, state);
    say(fmt::format("[2/3] train: done ({} s)", static_cast<int>(trained_model.seconds)));
  }

  // 3. Held-out test trials, both planners (reported, never used to choose anything here).
  if (!stages.contains("evaluate") && o.eval_trials > 0) {
    const nn::Model model = nn::Model::Load(out);
    eval::RunOptions ro;
    ro.trials = o.eval_trials;
    ro.trials_per_kit_pose = std::max(1, std::min(8, o.eval_trials / 5));
    ro.seed = eval::kFirstTestSeed;
    ro.camera.sensor = sensor;
    ro.workspace = model.info().workspace;
    Json evaluation = Json::object();
    Json summary = Json::object();
    for (const char* name : {"paper", "full"}) {
      say(fmt::format("[3/3] evaluate: {} test trials (seed {}), {} planner", o.eval_trials, ro.seed, name));
      const planning::PlannerOptions planner = planning::PlannerPreset(name);
      eval::TrialReport report = eval::RunTrials({kit}, eval::Form2FitPolicyFactory(model, planner), ro);
      report.model = out.string();
      report.planner = name;
      report.planner_options = eval::PlannerOptionsJson(planner);
      evaluation[name] = report.ToJson(false);
      const Interval ci = report.ci95();
      summary[name] = {{"success_rate", report.success_rate()}, {"ci95", {ci.lo, ci.hi}}, {"placements", report.placements()}};
    }
    WriteJsonFile(out / "evaluation.json", evaluation);
    stages["evaluate"] = {{"trials", o.eval_trials}, {"seed", ro.seed}, {"sensor", sensor.name}, {"planners", summary}};
    WriteJsonFile(state_path, state);
  }
  return state;
}

}  // namespace form2fit::learn
