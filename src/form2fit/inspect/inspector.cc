#include "form2fit/inspect/inspector.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <deque>
#include <fstream>
#include <iterator>
#include <limits>
#include <mutex>
#include <optional>
#include <vector>

#include <fmt/format.h>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "form2fit/common/error.h"
#include "form2fit/common/json.h"
#include "form2fit/common/random.h"
#include "form2fit/common/version.h"
#include "form2fit/data/dataset_check.h"
#include "form2fit/data/dataset_reader.h"
#include "form2fit/eval/cell.h"
#include "form2fit/eval/runner.h"
#include "form2fit/eval/trial_report.h"
#include "form2fit/eval/tsne.h"
#include "form2fit/inspect/safe_path.h"
#include "form2fit/kits/kit_model.h"
#include "form2fit/nn/model.h"
#include "form2fit/nn/options.h"
#include "form2fit/perception/heightmap.h"
#include "form2fit/perception/heightmap_cues.h"
#include "form2fit/perception/sensor_profile.h"
#include "form2fit/planning/planner.h"

namespace form2fit::inspect {

namespace fs = std::filesystem;

namespace {

/// Scenes kept with their network outputs (the oldest is dropped first).
constexpr size_t kSceneCache = 12;
/// Candidates and dataset correspondences listed per answer.
constexpr int kListedCandidates = 10;
constexpr size_t kListedCorrespondences = 60;
/// t-SNE colouring: descriptors embedded (the others take their nearest's colour) and iterations.
constexpr int kTsnePoints = 600;
constexpr int kTsneIterations = 400;
/// Fewer raised pixels than this: no t-SNE (the scene stays gray).
constexpr int kTsneMinPoints = 32;

/// A request the inspector answers with an error status.
struct HttpError : std::runtime_error {
  HttpError(int status, const std::string& what) : std::runtime_error(what), status(status) {}
  int status;
};
HttpError BadRequest(const std::string& what) { return HttpError(400, what); }
HttpError NotFound(const std::string& what) { return HttpError(404, what); }

/// Any text a request brought in (a scene name, say) may be invalid UTF-8: replaced, not thrown.
Reply JsonReply(const Json& j, int status = 200) {
  return Reply{status, "application/json", j.dump(-1, ' ', false, Json::error_handler_t::replace)};
}

Reply PngReply(const cv::Mat& image) {
  std::vector<uint8_t> bytes;
  if (!cv::imencode(".png", image, bytes)) throw std::runtime_error("could not encode a PNG");
  return Reply{200, "image/png", std::string(bytes.begin(), bytes.end())};
}

const std::string& Param(const Params& params, const std::string& name) {
  const auto it = params.find(name);
  if (it == params.end() || it->second.empty()) throw BadRequest(fmt::format("missing parameter '{}'", name));
  return it->second;
}

std::string ParamOr(const Params& params, const std::string& name, const std::string& fallback) {
  const auto it = params.find(name);
  return it == params.end() || it->second.empty() ? fallback : it->second;
}

/// A whole number in [lo, hi] (digits only: no sign, spaces or exponent).
int64_t ParseInteger(const std::string& text, const std::string& what, int64_t lo, int64_t hi) {
  if (text.empty() || text.size() > 18 || !std::all_of(text.begin(), text.end(), [](char c) { return c >= '0' && c <= '9'; }))
    throw BadRequest(fmt::format("{}: '{}' is not a whole number", what, text.substr(0, 40)));
  const int64_t v = std::stoll(text);
  if (v < lo || v > hi) throw BadRequest(fmt::format("{}: {} is outside [{}, {}]", what, v, lo, hi));
  return v;
}

int IntParam(const Params& params, const std::string& name, int lo, int hi) {
  return static_cast<int>(ParseInteger(Param(params, name), name, lo, hi));
}

double NumberParam(const Params& params, const std::string& name, double lo, double hi) {
  const std::string& text = Param(params, name);
  size_t used = 0;
  double v = 0;
  try {
    v = std::stod(text, &used);
  } catch (const std::exception&) {
    used = 0;
  }
  if (used != text.size() || !std::isfinite(v)) throw BadRequest(fmt::format("{}: '{}' is not a number", name, text.substr(0, 40)));
  if (v < lo || v > hi) throw BadRequest(fmt::format("{}: {} is outside [{}, {}]", name, v, lo, hi));
  return v;
}

std::vector<std::string> Split(const std::string& text, char sep) {
  std::vector<std::string> parts;
  size_t start = 0;
  for (size_t i = 0; i <= text.size(); ++i)
    if (i == text.size() || text[i] == sep) {
      parts.push_back(text.substr(start, i - start));
      start = i + 1;
    }
  return parts;
}

Json Rc(const Eigen::Vector2d& rc) { return {rc.x(), rc.y()}; }

/// A [0, 1] image (CV_32FC1) in the viridis colours (BGR); `invalid` (CV_8UC1, optional) cells gray.
cv::Mat Viridis(const cv::Mat& unit, const cv::Mat& invalid = {}) {
  cv::Mat u8, colour;
  unit.convertTo(u8, CV_8UC1, 255.0);
  cv::applyColorMap(u8, colour, cv::COLORMAP_VIRIDIS);
  if (!invalid.empty()) colour.setTo(cv::Scalar(48, 48, 48), invalid);
  return colour;
}

cv::Mat Probabilities(const cv::Mat& logits) {
  cv::Mat p;
  cv::exp(-logits, p);
  p = 1.0 / (1.0 + p);
  return p;
}

Json Range(const cv::Mat& m) {
  double lo = 0, hi = 0;
  cv::minMaxLoc(m, &lo, &hi);
  return {lo, hi};
}

/// The sensor's name in an eval report (its profile under config.sensor).
std::string SensorName(const Json& report) {
  const Json config = report.value("config", Json::object());
  const Json sensor = config.is_object() ? config.value("sensor", Json::object()) : Json::object();
  return sensor.is_object() ? sensor.value("name", std::string()) : std::string();
}

/// The distances of one object pixel's descriptor to every kit-half pixel at every rotation.
struct Distances {
  Eigen::Vector2i pick;                      // network pixel of the object half
  Eigen::Vector2d pick_rc;                   // its centre on the full grid
  int rows = 0, cols = 0;                    // the kit half at network resolution
  std::vector<Eigen::VectorXf> by_rotation;  // rows * cols each, +inf off the rotated window
  float lo = 0, hi = 0;
};

struct Scene {
  std::string id, description;
  perception::Heightmap full;
  std::unique_ptr<planning::NetworkOutputs> net;
  std::map<std::string, Json> plans;  // by planner
  cv::Mat tsne;                       // BGR colours at network resolution, full grid
  double network_seconds = 0;         // the networks' time, once for the scene
  std::shared_ptr<const Distances> clicked;  // the last click's (its JSON, then its strip)
};

}  // namespace

struct Inspector::Impl {
  Sources src;
  std::unique_ptr<nn::Model> model;
  geometry::WorkspaceConfig grid;
  std::string grid_from;
  std::vector<kits::KitModel> kits;
  std::unique_ptr<data::DatasetReader> dataset;
  std::optional<Json> dataset_check;
  std::optional<Json> report;  // success.json
  std::mutex mutex;
  std::map<std::string, std::shared_ptr<Scene>> scenes;
  std::deque<std::string> scene_order;

  geometry::Workspace workspace() const { return geometry::Workspace(grid); }

  const nn::Model& Model() const {
    if (!model) throw NotFound("no model: start form2fit inspect with --model DIR (or a shipped model's name)");
    return *model;
  }

  data::DatasetReader& Dataset() {
    if (src.data.empty()) throw NotFound("no dataset: start form2fit inspect with --data DIR");
    if (!dataset) dataset = std::make_unique<data::DatasetReader>(src.data);
    return *dataset;
  }

  const Json& Report() {
    if (src.eval.empty()) throw NotFound("no evaluation: start form2fit inspect with --eval DIR (an eval success --out folder)");
    if (!report) {
      const fs::path file = src.eval / "success.json";
      if (!fs::exists(file)) throw NotFound(fmt::format("{}: not found (eval success --out DIR writes it)", file.string()));
      Json j = ReadJsonFile(file);
      const JsonField root(j, file.string(), "");
      root.At("per_trial").ExpectArray();
      for (size_t t = 0; t < root.At("per_trial").size(); ++t) root.At("per_trial").At(t).At("steps").ExpectArray();
      report = std::move(j);
    }
    return *report;
  }

  const Json& ReportStep(int trial, int step) {
    const Json& trials = Report()["per_trial"];
    if (trial < 0 || trial >= static_cast<int>(trials.size()))
      throw NotFound(fmt::format("trial {}: the evaluation has trials 0-{}", trial, static_cast<int>(trials.size()) - 1));
    const Json& steps = trials[static_cast<size_t>(trial)]["steps"];
    if (step < 0 || step >= static_cast<int>(steps.size()))
      throw NotFound(fmt::format("trial {} step {}: the trial has {} steps", trial, step, steps.size()));
    return steps[static_cast<size_t>(step)];
  }

  std::shared_ptr<Scene> LoadScene(const std::string& id) {
    const std::vector<std::string> parts = Split(id, ':');
    auto scene = std::make_shared<Scene>();
    scene->id = id;
    if (parts[0] == "heightmap" && parts.size() == 1) {
      if (src.heightmap.empty()) throw NotFound("no heightmap: start form2fit inspect with --heightmap DIR");
      scene->full = perception::ReadHeightmap(src.heightmap, "heightmap");
      scene->description = fmt::format("heightmap {}", src.heightmap.string());
    } else if (parts[0] == "sim" && parts.size() == 2) {
      if (kits.empty()) throw NotFound("no simulated cell: start form2fit inspect with --kit NAME [--seed S]");
      const uint64_t seed = static_cast<uint64_t>(ParseInteger(parts[1], "scene seed", 0, std::numeric_limits<int64_t>::max()));
      eval::RunOptions opt;
      opt.seed = seed;
      opt.trials = 1;
      opt.workspace = grid;
      opt.camera.sensor = perception::LoadSensorProfile(src.sensor);
      eval::Cell cell(kits, opt);
      scene->full = cell.Observe().heightmap;
      scene->description = fmt::format("simulated cell: {}, seed {} (trial 0 of eval success --seed {}), sensor {}", src.kit, seed, seed,
                                       opt.camera.sensor.name);
    } else if (parts[0] == "data" && parts.size() == 3) {
      const int seq = static_cast<int>(ParseInteger(parts[1], "scene sequence", 0, 1 << 30));
      const int step = static_cast<int>(ParseInteger(parts[2], "scene step", 0, 99));
      scene->full = ReadDatasetStep(seq, step).record.step.after;
      scene->description = fmt::format("dataset {}, sequence {} step {}, after the disassembly step", src.data.string(), seq, step);
    } else if (parts[0] == "eval" && parts.size() == 3) {
      const int trial = static_cast<int>(ParseInteger(parts[1], "scene trial", 0, 1 << 20));
      const int step = static_cast<int>(ParseInteger(parts[2], "scene step", 0, 1 << 20));
      const Json& s = ReportStep(trial, step);
      if (!s.contains("heightmap") || !s["heightmap"].is_string())
        throw NotFound(fmt::format("trial {} step {}: no heightmap recorded (run eval success --out DIR without --no-observations)", trial, step));
      const std::string prefix = s["heightmap"].get<std::string>();
      // Its three files through the one check: a report cannot name files outside its folder.
      fs::path folder;
      for (const char* suffix : {"_gray.png", "_depth.png", "_depth.json"}) {
        std::string why;
        const auto file = ResolveUnder(src.eval, prefix + suffix, &why);
        if (!file) throw NotFound(fmt::format("{}: {}", (src.eval / (prefix + suffix)).string(), why));
        if (!folder.empty() && file->parent_path() != folder) throw NotFound(fmt::format("{}: its files lie in different folders", prefix));
        folder = file->parent_path();
      }
      scene->full = perception::ReadHeightmap(folder, fs::path(prefix).filename().string());
      scene->description = fmt::format("evaluation {}, trial {} step {}", src.eval.string(), trial, step);
    } else {
      throw BadRequest(fmt::format("scene '{}': expected heightmap, sim:SEED, data:SEQ:STEP or eval:TRIAL:STEP", id.substr(0, 60)));
    }
    return scene;
  }

  Scene& GetScene(const Params& params) {
    const std::string& id = Param(params, "scene");
    auto it = scenes.find(id);
    if (it != scenes.end()) return *it->second;
    std::shared_ptr<Scene> scene = LoadScene(id);
    if (scene_order.size() >= kSceneCache) {
      scenes.erase(scene_order.front());
      scene_order.pop_front();
    }
    scenes[id] = scene;
    scene_order.push_back(id);
    return *scene;
  }

  const planning::NetworkOutputs& Networks(Scene& scene) {
    if (!scene.net) {
      const auto t0 = std::chrono::steady_clock::now();
      scene.net = std::make_unique<planning::NetworkOutputs>(planning::RunNetworks(Model(), scene.full, workspace()));
      scene.network_seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    }
    return *scene.net;
  }

  data::StepSample ReadDatasetStep(int seq, int step) {
    data::DatasetReader& reader = Dataset();
    const auto steps = reader.Steps();
    if (std::find(steps.begin(), steps.end(), std::make_pair(seq, step)) == steps.end())
      throw NotFound(fmt::format("{}: no sequence {} step {} in the dataset", src.data.string(), seq, step));
    return reader.ReadStep(seq, step);
  }

  // --- routes -------------------------------------------------------------------------------

  Json Status() {
    Json j = {{"version", Version()}, {"commit", BuildCommit()}, {"workspace", geometry::ToJson(grid)}, {"workspace_from", grid_from}};
    j["model"] = nullptr;
    if (model) {
      const nn::ModelInfo& info = model->info();
      j["model"] = {{"path", src.model.string()}, {"nets", info.nets}, {"downsample", info.network.downsample},
                    {"rotations", info.network.rotations}};
    }
    auto path_or_null = [](const fs::path& p) { return p.empty() ? Json(nullptr) : Json(p.string()); };
    j["data"] = path_or_null(src.data);
    j["eval"] = path_or_null(src.eval);
    j["heightmap"] = path_or_null(src.heightmap);
    j["kit"] = kits.empty() ? Json(nullptr) : Json(src.kit);
    j["seed"] = src.seed;
    j["sensor"] = src.sensor;
    Json scene = nullptr;
    if (!src.heightmap.empty()) {
      scene = "heightmap";
    } else if (!kits.empty()) {
      scene = fmt::format("sim:{}", src.seed);
    }
    j["default_scene"] = scene;
    return j;
  }

  Json SceneInfo(const Params& params) {
    Scene& s = GetScene(params);
    double lo = 0, hi = 0;
    cv::minMaxLoc(s.full.height, &lo, &hi);
    Json j = {{"id", s.id},         {"description", s.description}, {"rows", s.full.rows()},
              {"cols", s.full.cols()}, {"half_cols", s.full.cols() / 2}, {"pixel_size_mm", grid.pixel_size * 1e3},
              {"max_height_mm", hi * 1e3}};
    if (model) {
      j["downsample"] = model->info().network.downsample;
      j["rotations"] = model->info().network.rotations;
    }
    return j;
  }

  Reply HeightmapPng(const Params& params) {
    Scene& s = GetScene(params);
    const std::string channel = ParamOr(params, "channel", "gray");
    if (channel == "gray") return PngReply(s.full.gray);
    if (channel != "depth") throw BadRequest(fmt::format("channel: '{}' (known: gray, depth)", channel.substr(0, 40)));
    double lo = 0, hi = 0;
    cv::minMaxLoc(s.full.height, &lo, &hi);
    cv::Mat unit = s.full.height / std::max(hi, 1e-6);
    return PngReply(Viridis(unit));
  }

  static std::string PlannerParam(const Params& params, const std::string& fallback) {
    const std::string name = ParamOr(params, "planner", fallback);
    if (name != "paper" && name != "full") throw BadRequest(fmt::format("planner: '{}' (known: paper, full)", name.substr(0, 40)));
    return name;
  }

  Json PlanJson(const Params& params) {
    Scene& s = GetScene(params);
    const std::string planner = PlannerParam(params, "full");
    const auto found = s.plans.find(planner);
    if (found != s.plans.end()) return found->second;
    const planning::NetworkOutputs& net = Networks(s);
    const auto t1 = std::chrono::steady_clock::now();
    const planning::Plan plan = planning::PlanStep(Model(), s.full, workspace(), planning::PlannerPreset(planner), net);
    Json j = plan.ToJson();
    j["planner"] = planner;
    j["scene"] = s.id;
    j["search_seconds"] = std::chrono::duration<double>(std::chrono::steady_clock::now() - t1).count();
    j["network_seconds"] = s.network_seconds;
    const int ds = Model().info().network.downsample;
    auto list = [&](const std::vector<planning::Candidate>& cands, int col0) {
      Json out = Json::array();
      for (size_t i = 0; i < cands.size() && static_cast<int>(i) < kListedCandidates; ++i)
        out.push_back({{"rc", {cands[i].pixel.x() * ds + ds / 2.0, col0 + cands[i].pixel.y() * ds + ds / 2.0}},
                       {"probability", cands[i].probability}});
      return out;
    };
    j["picks"] = list(plan.picks, s.full.cols() / 2);
    j["places"] = list(plan.places, 0);
    j["suction_range"] = Range(Probabilities(net.suction_logits));
    j["place_range"] = Range(Probabilities(net.place_logits));
    s.plans[planner] = j;
    return j;
  }

  Reply MapPng(const Params& params) {
    Scene& s = GetScene(params);
    const std::string map = Param(params, "map");
    const planning::NetworkOutputs& net = Networks(s);
    if (map == "suction") return PngReply(Viridis(Probabilities(net.suction_logits)));
    if (map == "place") return PngReply(Viridis(Probabilities(net.place_logits)));
    throw BadRequest(fmt::format("map: '{}' (known: suction, place)", map.substr(0, 40)));
  }

  static Reply ColorbarPng() {
    cv::Mat ramp(1, 256, CV_32FC1);
    for (int i = 0; i < 256; ++i) ramp.at<float>(0, i) = i / 255.f;
    return PngReply(Viridis(ramp));
  }

  /// The distances at the clicked pixel, kept for the scene's last click (the page asks for its
  /// JSON and then its strip).
  const Distances& DistancesAt(Scene& s, const Params& params) {
    const geometry::Workspace ws = workspace();
    const double row = NumberParam(params, "row", 0, ws.rows() - 1e-9), col = NumberParam(params, "col", 0, ws.cols() - 1e-9);
    if (col < ws.half_cols()) throw BadRequest(fmt::format("col: {} is on the kit half; click a pixel of the object half (columns {}-{})", col,
                                                           ws.half_cols(), ws.cols() - 1));
    const planning::NetworkOutputs& net = Networks(s);
    const int ds = Model().info().network.downsample;
    const Eigen::Vector2i pick(std::min(static_cast<int>(row) / ds, net.object.rows - 1),
                               std::min((static_cast<int>(col) - ws.half_cols()) / ds, net.object.cols - 1));
    if (s.clicked && s.clicked->pick == pick) return *s.clicked;
    Distances d;
    d.pick = pick;
    d.pick_rc = Eigen::Vector2d(d.pick.x() * ds + ds / 2.0, ws.half_cols() + d.pick.y() * ds + ds / 2.0);
    d.rows = net.place_logits.rows;
    d.cols = net.place_logits.cols;
    std::vector<planning::Candidate> places;
    places.reserve(static_cast<size_t>(d.rows * d.cols));
    for (int r = 0; r < d.rows; ++r)
      for (int c = 0; c < d.cols; ++c) places.push_back({Eigen::Vector2i(r, c), 0.f});
    const planning::MatchResult m = planning::MatchCandidates(net.object, net.kit, {{d.pick, 0.f}}, places, 0);
    d.lo = std::numeric_limits<float>::infinity();
    d.hi = -d.lo;
    for (const Eigen::MatrixXf& k : m.distances) {
      d.by_rotation.push_back(k.row(0).transpose());
      for (Eigen::Index i = 0; i < k.cols(); ++i)
        if (std::isfinite(k(0, i))) {
          d.lo = std::min(d.lo, k(0, i));
          d.hi = std::max(d.hi, k(0, i));
        }
    }
    s.clicked = std::make_shared<const Distances>(std::move(d));
    return *s.clicked;
  }

  Json Correspond(const Params& params) {
    const auto t0 = std::chrono::steady_clock::now();
    Scene& s = GetScene(params);
    const std::string planner = PlannerParam(params, "paper");
    const Distances& d = DistancesAt(s, params);
    const int ds = Model().info().network.downsample;
    const int R = static_cast<int>(d.by_rotation.size());
    Json per = Json::array();
    Json best = nullptr;
    double best_distance = std::numeric_limits<double>::infinity();
    for (int k = 0; k < R; ++k) {
      Eigen::Index i = 0;
      const float v = d.by_rotation[static_cast<size_t>(k)].minCoeff(&i);
      const double theta = geometry::WrapAngle(-nn::RotationAngle(k, R)) * 180 / M_PI;
      if (!std::isfinite(v)) {
        per.push_back({{"rotation_index", k}, {"theta_deg", theta}, {"distance", nullptr}});
        continue;
      }
      const Eigen::Vector2d q(static_cast<double>(i / d.cols) * ds + ds / 2.0, static_cast<double>(i % d.cols) * ds + ds / 2.0);
      const Json entry = {{"rotation_index", k}, {"theta_deg", theta}, {"q_rc", Rc(q)}, {"distance", v}};
      per.push_back(entry);
      if (v < best_distance) {
        best_distance = v;
        best = entry;
      }
    }
    // What the planner chooses with this pick alone (plan --pick ROW,COL --planner P).
    planning::PlannerOptions options = planning::PlannerPreset(planner);
    options.pick_mask = planning::PickMaskAt(d.pick_rc, workspace(), ds);
    const planning::Plan plan = planning::PlanStep(Model(), s.full, workspace(), options, Networks(s));
    Json match = {{"planner", planner}, {"valid", plan.valid}};
    if (plan.valid) {
      match["p_rc"] = Rc(plan.pick_rc);
      match["q_rc"] = Rc(plan.place_rc);
      match["rotation_index"] = plan.rotation;
      match["theta_deg"] = plan.theta * 180 / M_PI;
      match["distance"] = plan.distance;
    } else {
      match["why"] = "no pick here: the planner picks only on raised cells of the object half";
    }
    const std::string row = Param(params, "row"), col = Param(params, "col");
    return {{"scene", s.id},
            {"pick_rc", Rc(d.pick_rc)},
            {"rotations", per},
            {"best", best},
            {"distance_range", {d.lo, d.hi}},
            {"image", fmt::format("/api/correspond.png?scene={}&row={}&col={}", s.id, row, col)},
            {"image_rows", d.rows},
            {"image_cols", d.cols},
            {"downsample", ds},
            {"planner_match", match},
            {"seconds", std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count()}};
  }

  Reply CorrespondPng(const Params& params) {
    Scene& s = GetScene(params);
    const Distances& d = DistancesAt(s, params);
    const int R = static_cast<int>(d.by_rotation.size());
    cv::Mat strip(d.rows, d.cols * R, CV_8UC3);
    const float span = std::max(d.hi - d.lo, 1e-6f);
    for (int k = 0; k < R; ++k) {
      cv::Mat unit(d.rows, d.cols, CV_32FC1), invalid(d.rows, d.cols, CV_8UC1, cv::Scalar(0));
      for (int r = 0; r < d.rows; ++r)
        for (int c = 0; c < d.cols; ++c) {
          const float v = d.by_rotation[static_cast<size_t>(k)](r * d.cols + c);
          if (std::isfinite(v)) {
            unit.at<float>(r, c) = (d.hi - v) / span;  // near (a good match) is bright
          } else {
            unit.at<float>(r, c) = 0;
            invalid.at<uint8_t>(r, c) = 255;
          }
        }
      Viridis(unit, invalid).copyTo(strip(cv::Rect(k * d.cols, 0, d.cols, d.rows)));
    }
    return PngReply(strip);
  }

  Reply TsnePng(const Params& params) {
    Scene& s = GetScene(params);
    if (s.tsne.empty()) {
      const planning::NetworkOutputs& net = Networks(s);
      const int rows = net.object.rows, half = net.object.cols;
      // Every raised pixel's descriptor: the object half's, and the kit half's in the unturned
      // kit window (rotation 0).
      cv::Mat heights;
      cv::resize(s.full.height, heights, cv::Size(2 * half, rows), 0, 0, cv::INTER_AREA);
      const nn::DescriptorMap& kit0 = net.kit.rotations.at(0);
      std::vector<std::pair<Eigen::Vector2i, const float*>> pixels;
      for (int r = 0; r < rows; ++r)
        for (int c = 0; c < 2 * half; ++c) {
          if (heights.at<float>(r, c) < perception::kKitMinHeight) continue;
          if (c >= half) {
            pixels.push_back({Eigen::Vector2i(r, c), net.object.at(r, c - half)});
            continue;
          }
          const Eigen::Vector2d w = net.kit.window.ToWindow(Eigen::Vector2d(r + 0.5, c + 0.5));
          const int wr = static_cast<int>(std::floor(w.x())), wc = static_cast<int>(std::floor(w.y()));
          if (wr >= 0 && wr < kit0.rows && wc >= 0 && wc < kit0.cols) pixels.push_back({Eigen::Vector2i(r, c), kit0.at(wr, wc)});
        }
      const int dim = net.object.dim;
      cv::Mat colours(rows, 2 * half, CV_8UC3);
      cv::Mat gray;
      cv::resize(s.full.gray, gray, colours.size(), 0, 0, cv::INTER_AREA);
      cv::cvtColor(gray / 3, colours, cv::COLOR_GRAY2BGR);
      const int n = static_cast<int>(pixels.size());
      if (n >= kTsneMinPoints) {
        Eigen::MatrixXd X(n, dim);
        for (int i = 0; i < n; ++i)
          for (int k = 0; k < dim; ++k) X(i, k) = pixels[static_cast<size_t>(i)].second[k];
        eval::TsneOptions to;
        to.iterations = kTsneIterations;
        to.exaggeration_iterations = kTsneIterations / 4;
        Rng rng = MakeRng(0);
        const eval::SubsetEmbedding e = eval::EmbedThroughSubset(X, kTsnePoints, to, rng);
        const Eigen::MatrixXd rgb = eval::ToColours(e.tsne.embedding);
        for (int i = 0; i < n; ++i) {
          const int j = e.nearest[static_cast<size_t>(i)];
          const Eigen::Vector2i& p = pixels[static_cast<size_t>(i)].first;
          colours.at<cv::Vec3b>(p.x(), p.y()) =
              cv::Vec3b(static_cast<uint8_t>(rgb(j, 2)), static_cast<uint8_t>(rgb(j, 1)), static_cast<uint8_t>(rgb(j, 0)));
        }
      }
      s.tsne = colours;
    }
    return PngReply(s.tsne);
  }

  Json DatasetIndex() {
    data::DatasetReader& reader = Dataset();
    const Json& manifest = reader.manifest();
    std::map<int, std::vector<int>> steps;
    for (const auto& [seq, step] : reader.Steps()) steps[seq].push_back(step);
    Json sequences = Json::array();
    for (const Json& s : manifest.at("sequences")) {
      const int id = s.at("id").get<int>();
      sequences.push_back({{"id", id}, {"split", s.value("split", "")}, {"complete", s.value("complete", false)}, {"steps", steps[id]}});
    }
    return {{"path", src.data.string()},
            {"kit", manifest.value("kit", "")},
            {"seed", manifest.value("seed", Json(nullptr))},
            {"workspace", manifest.value("workspace", Json(nullptr))},
            {"sequences", sequences}};
  }

  Json DatasetCheck() {
    Dataset();
    if (!dataset_check) dataset_check = data::CheckDataset(src.data).ToJson();
    return *dataset_check;
  }

  Json DatasetStep(const Params& params) {
    const int seq = IntParam(params, "seq", 0, 1 << 30), step = IntParam(params, "step", 0, 99);
    const data::StepSample sample = ReadDatasetStep(seq, step);
    const data::DisassemblyStep& d = sample.record.step;
    const int half = sample.record.step.before.cols() / 2;
    Json failed = Json::array();
    for (const auto& rc : d.failed_rc) failed.push_back(Rc(rc));
    Json corr = Json::array();
    const auto& all = sample.labels.correspondences;
    const size_t stride = std::max<size_t>(1, (all.size() + kListedCorrespondences - 1) / kListedCorrespondences);
    for (size_t i = 0; i < all.size(); i += stride)
      corr.push_back({{"hole_rc", {all[i].hole_rc.x() + 0.5, all[i].hole_rc.y() + 0.5}},
                      {"object_rc", {all[i].object_rc.x(), all[i].object_rc.y() + half}}});
    const std::string rel = fs::relative(sample.dir, src.data).generic_string();
    auto file = [&](const std::string& name) { return fmt::format("/files/data/{}/{}", rel, name); };
    return {{"sequence", seq},
            {"step", step},
            {"split", data::SplitName(sample.split)},
            {"folder", rel},
            {"action", {{"p_rc", Rc(d.p_rc)}, {"q_rc", Rc(d.q_rc)}, {"theta_deg", d.theta * 180 / M_PI}, {"failed_rc", failed}}},
            {"hole_cells", cv::countNonZero(sample.labels.hole_mask)},
            {"object_cells", cv::countNonZero(sample.labels.object_mask)},
            {"correspondences", all.size()},
            {"correspondences_shown", corr},
            {"half_cols", half},
            {"files",
             {{"before_gray", file("before_gray.png")},
              {"after_gray", file("after_gray.png")},
              {"hole_mask", file("hole_mask.png")},
              {"object_mask", file("object_mask.png")},
              {"step_json", file("step.json")}}},
            {"scene", fmt::format("data:{}:{}", seq, step)}};
  }

  Json EvalIndex() {
    const Json& r = Report();
    Json trials = Json::array();
    std::map<std::string, int> modes;
    int not_sealed = 0;
    for (const Json& t : r["per_trial"]) {
      Json steps = Json::array();
      const Json labels = t.value("labels", Json::array());
      int index = 0;
      for (const Json& s : t["steps"]) {
        const int object = s.value("object", -1);
        Json row = {{"step", index++},
                    {"object", object},
                    {"label", object >= 0 && object < static_cast<int>(labels.size()) ? labels[static_cast<size_t>(object)] : Json(nullptr)},
                    {"sealed", s.value("sealed", false)},
                    {"acted", s.contains("action")},
                    {"first_placement", s.value("first_placement", false)},
                    {"success", s.value("success", false)},
                    {"intervention", s.value("intervention", false)},
                    {"planner_failure", s.value("planner_failure", false)},
                    {"has_heightmap", s.contains("heightmap")}};
        if (s.value("first_placement", false)) {
          const std::string mode = s.contains("failure_mode") ? s["failure_mode"].get<std::string>() : eval::FailureModeOf(s);
          row["failure_mode"] = mode;
          ++modes[mode];
        }
        if (s.contains("action") && !s.value("sealed", false)) ++not_sealed;
        steps.push_back(row);
      }
      trials.push_back({{"trial", t.value("trial", 0)}, {"placed", t.value("placed", Json::array())}, {"labels", labels}, {"steps", steps}});
    }
    return {{"path", src.eval.string()},
            {"kit", r.value("kit", "")},
            {"model", r.value("model", "")},
            {"planner", r.value("planner", Json(nullptr))},
            {"seed", r.value("seed", Json(nullptr))},
            {"sensor", SensorName(r)},
            {"success_rate", r.value("success_rate", Json(nullptr))},
            {"ci95", r.value("ci95", Json(nullptr))},
            {"commit", r.value("commit", "")},
            {"failure_modes", modes},
            {"not_sealed", not_sealed},
            {"trials", trials}};
  }

  Json EvalStep(const Params& params) {
    const int trial = IntParam(params, "trial", 0, 1 << 20), step = IntParam(params, "step", 0, 1 << 20);
    Json s = ReportStep(trial, step);
    const Json& t = Report()["per_trial"][static_cast<size_t>(trial)];
    const int object = s.value("object", -1);
    const Json labels = t.value("labels", Json::array());
    if (object >= 0 && object < static_cast<int>(labels.size())) s["label"] = labels[static_cast<size_t>(object)];
    if (s.value("first_placement", false) && !s.contains("failure_mode")) s["failure_mode"] = eval::FailureModeOf(s);
    s["trial"] = trial;
    s["step"] = step;
    if (s.contains("heightmap")) s["scene"] = fmt::format("eval:{}:{}", trial, step);
    return s;
  }

  Reply Route(const std::string& route, const Params& params) {
    if (route == "status") return JsonReply(Status());
    if (route == "scene") return JsonReply(SceneInfo(params));
    if (route == "heightmap.png") return HeightmapPng(params);
    if (route == "plan") return JsonReply(PlanJson(params));
    if (route == "map.png") return MapPng(params);
    if (route == "colorbar.png") return ColorbarPng();
    if (route == "correspond") return JsonReply(Correspond(params));
    if (route == "correspond.png") return CorrespondPng(params);
    if (route == "tsne.png") return TsnePng(params);
    if (route == "dataset") return JsonReply(DatasetIndex());
    if (route == "dataset/check") return JsonReply(DatasetCheck());
    if (route == "dataset/step") return JsonReply(DatasetStep(params));
    if (route == "eval") return JsonReply(EvalIndex());
    if (route == "eval/step") return JsonReply(EvalStep(params));
    throw NotFound(fmt::format("no API route '/api/{}' (docs/INSPECT.md lists them)", route.substr(0, 60)));
  }
};

Inspector::Inspector(Sources sources) : impl_(std::make_unique<Impl>()) {
  Impl& m = *impl_;
  m.src = std::move(sources);
  auto check_dir = [](const fs::path& dir, const std::string& flag) {
    if (!dir.empty() && !fs::is_directory(dir)) throw InputError(fmt::format("{}: {}: not a folder", flag, dir.string()));
  };
  check_dir(m.src.data, "--data");
  check_dir(m.src.eval, "--eval");
  check_dir(m.src.heightmap, "--heightmap");
  if (!m.src.model.empty()) {
    m.src.model = nn::ResolveModelDir(m.src.model);
    m.model = std::make_unique<nn::Model>(nn::Model::Load(m.src.model, m.src.device));
    m.grid = m.model->info().workspace;
    m.grid_from = "model";
  } else if (!m.src.data.empty()) {
    m.grid = m.Dataset().workspace().config();
    m.grid_from = "data";
  } else {
    m.grid_from = "default";
  }
  if (!m.src.kit.empty()) {
    perception::LoadSensorProfile(m.src.sensor);  // a bad --sensor fails here, not on the page
    m.kits = kits::LoadKits(m.src.kit, geometry::Workspace(m.grid));
  }
}

Inspector::~Inspector() = default;

Reply Inspector::Api(const std::string& route, const Params& params) {
  std::lock_guard<std::mutex> lock(impl_->mutex);
  try {
    return impl_->Route(route, params);
  } catch (const HttpError& e) {
    return JsonReply({{"error", e.what()}}, e.status);
  } catch (const MissingFileError& e) {
    return JsonReply({{"error", e.what()}}, 404);
  } catch (const InputError& e) {
    return JsonReply({{"error", e.what()}}, 400);
  } catch (const std::exception& e) {
    return JsonReply({{"error", fmt::format("internal error: {}", e.what())}}, 500);
  }
}

Reply Inspector::File(const std::string& root, const std::string& relative) const {
  const Sources& s = impl_->src;
  const std::map<std::string, fs::path> roots = {{"model", s.model}, {"data", s.data}, {"eval", s.eval}, {"heightmap", s.heightmap}};
  const auto it = roots.find(root);
  if (it == roots.end() || it->second.empty())
    return JsonReply({{"error", fmt::format("no folder '{}' was given to form2fit inspect", root.substr(0, 40))}}, 404);
  std::string why;
  const auto path = ResolveUnder(it->second, relative, &why);
  if (!path) return JsonReply({{"error", fmt::format("{}: refused: {}", relative.substr(0, 200), why)}}, why == "no such file" ? 404 : 403);
  const std::string type = ContentTypeOf(*path);
  if (type.empty()) return JsonReply({{"error", fmt::format("{}: refused: only PNG, JSON, CSV and text files are served", relative.substr(0, 200))}}, 403);
  std::ifstream in(*path, std::ios::binary);
  std::string bytes((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  if (!in.good() && !in.eof()) return JsonReply({{"error", fmt::format("{}: could not be read", path->string())}}, 500);
  return Reply{200, type, std::move(bytes)};
}

}  // namespace form2fit::inspect
