#pragma once
/// `eval add-auc`, the paper's Table I: test sequences collected by the disassembly pipeline, each
/// step's object lying in the object half with a ground-truth pose change into its hole; Form2Fit's
/// estimate from its descriptors (planning/pose_estimate) against ORB-PE (orb_pose.h); ADD per
/// step and the area under the accuracy-threshold curve up to 10 cm.

#include <filesystem>
#include <functional>
#include <optional>
#include <string>
#include <vector>

#include <opencv2/core.hpp>

#include "form2fit/common/json.h"
#include "form2fit/eval/orb_pose.h"
#include "form2fit/eval/paper_figures.h"
#include "form2fit/kits/kit_model.h"
#include "form2fit/perception/heightmap.h"
#include "form2fit/planning/pose_estimate.h"
#include "form2fit/planning/shape_fit.h"
#include "form2fit/sim/sim_camera.h"

namespace form2fit::eval {

struct AddAucOptions {
  int sequences = 25;   ///< test sequences per kit (the paper: 25).
  uint64_t seed = 1000; ///< the test collection's seed (training data used 1).
  int workers = 2;
  /// OUT/KIT/data: the collected test sequences (reused, or completed, when present);
  /// OUT/KIT/steps.json: every step's errors and estimates.
  std::filesystem::path out;
  planning::PoseEstimateOptions pose;
  /// Also report Form2Fit's estimate finished by the planner's shape fit (planning/shape_fit: the
  /// object's footprint nudged into the empty hole), as a third method "form2fit_shape_fit".
  bool shape_fit = true;
  planning::ShapeFitOptions shape;
  OrbOptions orb;
  sim::SimCameraOptions camera;
};

/// One kit and the model evaluated on it.
struct KitUnderTest {
  kits::KitModel kit;
  std::filesystem::path model;
};

/// One method's figures on one kit.
struct MethodAddAuc {
  double auc = 0;                       ///< unnormalised, up to kAddMaxThreshold (perfect 0.100).
  double valid = 0;                     ///< fraction of steps with an estimate.
  std::optional<double> add_median_mm;  ///< none when the median step has no estimate.
  int flips = 0;                        ///< estimates turned by more than 150 degrees, modulo symmetry.
  std::vector<double> accuracy;         ///< at AddAucResult::thresholds_m.
};

struct KitAddAuc {
  std::string kit;
  int steps = 0;
  MethodAddAuc form2fit, orb_pe;
  std::optional<MethodAddAuc> form2fit_shape_fit;  ///< with AddAucOptions::shape_fit.
  std::filesystem::path model, data;
  std::optional<AucFigures> paper;  ///< the paper's Table I row.
};

struct AddAucResult {
  std::vector<KitAddAuc> kits;  ///< in the order given.
  double mean_form2fit = 0, mean_orb_pe = 0;
  std::optional<double> mean_form2fit_shape_fit;
  std::vector<double> thresholds_m;
  Json config;  ///< sequences, seed and the methods' settings.
  std::string commit;
  /// add_auc.json: "kits" (by name: "form2fit", "orb_pe", "form2fit_shape_fit" with "auc",
  /// "valid", "add_median_mm", "flips", "accuracy"; "steps", "model", "data", "paper"), "mean",
  /// "paper_mean", "thresholds_m", "config", "commit".
  Json ToJson() const;
};

/// Runs the benchmark: collects (or completes) each kit's test sequences on the models' grid,
/// then every step's pose change by Form2Fit's descriptors, by them finished by the shape fit,
/// and by ORB-PE; writes OUT/KIT/steps.json. `progress(done, total)` after each step.
/// @throws InputError on a model without a matching network, models of different grids or an
/// unreadable test set.
AddAucResult EvalAddAuc(const std::vector<KitUnderTest>& kits, const AddAucOptions& options,
                        const std::function<void(int, int)>& progress = {});

/// Accuracy-threshold curves of every kit and method (BGR 8-bit), from add_auc.json's content.
cv::Mat DrawAddCurves(const Json& result);

}  // namespace form2fit::eval
