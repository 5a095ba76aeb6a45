// A trained model: its maps and descriptors as arrays, and the planner on a heightmap.

#include <chrono>
#include <cstring>

#include <fmt/format.h>
#include <pybind11/stl.h>
#include <pybind11/stl/filesystem.h>

#include "convert.h"
#include "form2fit/common/error.h"
#include "form2fit/eval/policy.h"
#include "form2fit/eval/runner.h"
#include "form2fit/geometry/workspace.h"
#include "form2fit/nn/model.h"
#include "form2fit/planning/planner.h"

namespace form2fit::python {

namespace {

/// `array` as a torch.Tensor sharing its memory when `torch` is true (torch.from_numpy).
py::object MaybeTensor(py::array array, bool torch) {
  if (!torch) return std::move(array);
  return py::module_::import("torch").attr("from_numpy")(array);
}

/// A logit map of the model (`network`: Model::SuctionLogits or PlaceLogits) on a half, with the
/// GIL released while the network runs, as numpy or torch.
auto LogitsBinding(cv::Mat (nn::Model::*network)(const perception::Heightmap&) const) {
  return [network](const nn::Model& model, const perception::Heightmap& half, bool torch) {
    cv::Mat logits;
    {
      py::gil_scoped_release release;
      logits = (model.*network)(half);
    }
    return MaybeTensor(MatToNumpy(logits), torch);
  };
}

py::array CandidatesArray(const std::vector<planning::Candidate>& cs) {
  py::array_t<float> out({py::ssize_t(cs.size()), py::ssize_t(3)});
  auto m = out.mutable_unchecked<2>();
  for (size_t i = 0; i < cs.size(); ++i) {
    m(i, 0) = float(cs[i].pixel.x());
    m(i, 1) = float(cs[i].pixel.y());
    m(i, 2) = cs[i].probability;
  }
  return out;
}

planning::PlannerOptions PlannerOf(const std::string& planner, const std::optional<py::array>& pick_mask,
                                   const std::optional<py::array>& place_mask) {
  planning::PlannerOptions o = planning::PlannerPreset(planner);
  if (pick_mask) o.pick_mask = NumpyToMat(*pick_mask, CV_8UC1, "pick_mask");
  if (place_mask) o.place_mask = NumpyToMat(*place_mask, CV_8UC1, "place_mask");
  o.Validate();
  return o;
}

/// The plan as Python values: Plan::ToJson's keys (the CLI's `plan --json`), "planner", and the
/// arrays: the two logit maps, the candidates ((row, col, probability) per row, network pixels of
/// their half), the landing footprint (full-grid (row, col)), and the action when valid.
py::dict PlanToPython(const planning::Plan& plan, const planning::PlannerOptions& options) {
  py::dict d = JsonToPython(plan.ToJson());
  d["planner"] = eval::PlannerName(options);
  d["suction_logits"] = MatToNumpy(plan.suction_logits);
  d["place_logits"] = MatToNumpy(plan.place_logits);
  d["picks"] = CandidatesArray(plan.picks);
  d["places"] = CandidatesArray(plan.places);
  d["landing_rc"] = PointsToNumpy(plan.landing_rc);
  if (plan.valid) {
    robot::PickPlaceAction a;
    a.p_W = plan.p_W;
    a.q_W = plan.q_W;
    a.theta = plan.theta;
    d["action"] = ActionToPython(a);
  } else {
    d["action"] = py::none();
  }
  return d;
}

geometry::Workspace ModelWorkspace(const nn::Model& model) { return geometry::Workspace(model.info().workspace); }

/// eval::Form2FitPolicy for Python: plans on heightmaps and masks picks that did not seal.
class Agent {
 public:
  Agent(const nn::Model& model, const std::string& planner)
      : policy_(model, planning::PlannerPreset(planner)), ws_(ModelWorkspace(model)) {}
  py::dict Act(const perception::Heightmap& heightmap) {
    eval::Decision d;
    {
      py::gil_scoped_release release;
      eval::Observation obs{{}, heightmap, ws_};
      Rng rng = MakeRng(0);
      d = policy_.Decide(obs, rng);
    }
    py::dict out = JsonToPython(d.plan);
    out["plan_seconds"] = d.plan_seconds;
    out["action"] = d.action ? py::object(ActionToPython(*d.action)) : py::object(py::none());
    return out;
  }
  void Feedback(bool sealed) {
    robot::PickPlaceResult r;
    r.suction_sealed = sealed;
    r.released = sealed;
    policy_.Feedback(r);
  }

 private:
  eval::Form2FitPolicy policy_;
  geometry::Workspace ws_;
};

}  // namespace

void BindModel(py::module_& m) {
  py::class_<nn::Model>(m, "Model", R"doc(
A trained model folder (model.json, suction.pt, place.pt, matching.pt). Maps and descriptors come
back as numpy arrays (float32, network resolution: the heightmap's cells / downsample), or as
torch.Tensor sharing the same memory with torch=True.)doc")
      .def_static(
          "load",
          [](const std::filesystem::path& dir_or_name, const std::string& device) {
            py::gil_scoped_release release;
            return nn::Model::Load(dir_or_name, device);
          },
          py::arg("dir_or_name"), py::arg("device") = "cpu", "Loads a model folder, or a shipped model by name ('fruits', 'training-kits')")
      .def_property_readonly(
          "info", [](const nn::Model& model) { return JsonToPython(model.info().json); }, "the whole model.json")
      .def_property_readonly("nets", [](const nn::Model& model) { return model.info().nets; })
      .def_property_readonly(
          "downsample", [](const nn::Model& model) { return model.info().network.downsample; }, "heightmap cells per network pixel")
      .def_property_readonly("workspace", &ModelWorkspace, "the grid the model was trained on; plans need heightmaps on it")
      .def("suction_logits", LogitsBinding(&nn::Model::SuctionLogits), py::arg("half"), py::arg("torch") = false,
           "Suction logits of a half heightmap (kit or object half): (rows x cols) float32")
      .def("place_logits", LogitsBinding(&nn::Model::PlaceLogits), py::arg("kit_half"), py::arg("torch") = false,
           "Place logits of a kit half: (rows x cols) float32")
      .def(
          "object_descriptors",
          [](const nn::Model& model, const perception::Heightmap& object_half, bool torch) {
            nn::DescriptorMap d;
            {
              py::gil_scoped_release release;
              d = model.ObjectDescriptors(object_half);
            }
            const std::vector<py::ssize_t> shape = {d.rows, d.cols, d.dim};
            return MaybeTensor(VectorToNumpy(std::move(d.data), shape), torch);
          },
          py::arg("object_half"), py::arg("torch") = false, "Matching descriptors of an object half: (rows x cols x dim) float32")
      .def(
          "kit_descriptors",
          [](const nn::Model& model, const perception::Heightmap& kit_half, bool torch) {
            nn::KitDescriptorSet set;
            {
              py::gil_scoped_release release;
              set = model.KitDescriptors(kit_half);
            }
            const auto& r0 = set.rotations.at(0);
            std::vector<float> all;
            all.reserve(set.rotations.size() * r0.data.size());
            for (const auto& r : set.rotations) all.insert(all.end(), r.data.begin(), r.data.end());
            py::dict out;
            out["descriptors"] =
                MaybeTensor(VectorToNumpy(std::move(all), {py::ssize_t(set.rotations.size()), r0.rows, r0.cols, r0.dim}), torch);
            out["window_centre"] = py::make_tuple(set.window.centre.x(), set.window.centre.y());
            out["window_size"] = set.window.size;
            return out;
          },
          py::arg("kit_half"), py::arg("torch") = false, R"doc(
Descriptors of a kit half's window (the kits' bounding box plus a margin) turned by each of the
rotations: {"descriptors": (rotations x size x size x dim) float32, "window_centre": (row, col)
in network pixels of the half, "window_size": size}. Rotation k turns the window by 2 pi k / K
counter-clockwise in (x = col, y = row) about its centre.)doc")
      .def(
          "plan",
          [](const nn::Model& model, const perception::Heightmap& heightmap, const std::string& planner,
             const std::optional<py::array>& pick_mask, const std::optional<py::array>& place_mask) {
            const planning::PlannerOptions options = PlannerOf(planner, pick_mask, place_mask);
            const geometry::Workspace ws = ModelWorkspace(model);
            planning::Plan plan;
            double seconds = 0;
            {
              py::gil_scoped_release release;
              const auto t0 = std::chrono::steady_clock::now();
              plan = planning::PlanStep(model, heightmap, ws, options);
              seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
            }
            py::dict out = PlanToPython(plan, options);
            out["plan_seconds"] = seconds;
            return out;
          },
          py::arg("heightmap"), py::arg("planner") = "full", py::arg("pick_mask") = py::none(), py::arg("place_mask") = py::none(), R"doc(
One assembly step (p, q, theta) on a full heightmap (kit half and object half) on the model's
grid, the call `form2fit plan` makes. planner: "full" (the paper's planner finished by the pose
fit, shape fit and flat picks) or "paper" (the networks and the descriptor search alone).
pick_mask / place_mask: optional uint8 arrays at network resolution of the object / kit half
(0: not there). Returns the keys of `form2fit plan --json` (valid, p_W_mm, q_W_mm, theta_rad,
...), "planner", "plan_seconds" (the C++ planning call's own time), "action" ({"pick", "place",
"theta"} in metres and radians, or None), and the
arrays suction_logits, place_logits, picks and places ((row, col, probability) rows) and
landing_rc.)doc")
      .def("__repr__", [](const nn::Model& model) {
        return fmt::format("Model(nets={}, downsample={})", fmt::join(model.info().nets, ","), model.info().network.downsample);
      });

  py::class_<Agent>(m, "Agent", R"doc(
The learned policy of the agent loop (`eval success`): plans on each heightmap with a model and
a planner, and after feedback(sealed=False) keeps its next picks away from the pick that did not
seal, as the cell's air-flow sensor tells it.)doc")
      .def(py::init<const nn::Model&, const std::string&>(), py::arg("model"), py::arg("planner") = "full", py::keep_alive<1, 2>())
      .def("act", &Agent::Act, py::arg("heightmap"),
           "The plan for this heightmap (the keys of Model.plan's JSON part, plan_seconds and action, None when no candidate)")
      .def("feedback", &Agent::Feedback, py::arg("sealed"), "What the last action's suction reported");

  m.def("set_threads", &nn::SetThreads, py::arg("threads") = 0,
        "libtorch's threads for everything that follows: > 0 exactly, 0 = OMP_NUM_THREADS, else every core the process may use; returns the number in use");
}

}  // namespace form2fit::python
