#pragma once
/// `eval add-auc`, the paper's Table I: test sequences collected by the disassembly pipeline, each
/// step's object lying in the object half with a ground-truth pose change into its hole; Form2Fit's
/// estimate from its descriptors (planning/pose_estimate) against ORB-PE (orb_pose.h); ADD per
/// step and the area under the accuracy-threshold curve up to 10 cm.

#include <filesystem>
#include <functional>
#include <string>
#include <vector>

#include <opencv2/core.hpp>

#include "form2fit/common/json.h"
#include "form2fit/eval/orb_pose.h"
#include "form2fit/perception/heightmap.h"
#include "form2fit/planning/pose_estimate.h"
#include "form2fit/planning/shape_fit.h"
#include "form2fit/kits/kit_model.h"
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

/// Runs the benchmark. The JSON has "kits" (per kit: "form2fit" and "orb_pe", and
/// "form2fit_shape_fit" when options.shape_fit, each with "auc",
/// "valid" (fraction with an estimate), "add_median_mm", "flips" (estimates turned by more than
/// 150 degrees, modulo the object's symmetry), "accuracy" (at "thresholds_m"); "steps";
/// the paper's figures), "mean" (AUC over kits per method), the configuration, seeds
/// and commit. `progress(done, total)` after each step.
/// @throws InputError on a model without a matching network or an unreadable test set.
Json EvalAddAuc(const std::vector<KitUnderTest>& kits, const AddAucOptions& options,
                const std::function<void(int, int)>& progress = {});

/// Accuracy-threshold curves of every kit and both methods (BGR 8-bit), from EvalAddAuc's JSON.
cv::Mat DrawAddCurves(const Json& result);

}  // namespace form2fit::eval
