#include "form2fit/eval/pose_benchmark.h"

#include <cmath>

#include <gtest/gtest.h>

#include "form2fit/eval/add_metric.h"
#include "form2fit/eval/orb_pose.h"
#include "form2fit/planning/pose_estimate.h"
#include "form2fit/sim/object_alone.h"

namespace form2fit::eval {
namespace {

// ORB-PE on the simulated cell: the floss box seen at two poses in the object half; the fit of
// the second view onto the first moves the object's model points onto their first pose.
TEST(OrbPose, RecoversTheTurnAndShiftBetweenTwoViewsOfTheFlossBox) {
  const geometry::Workspace ws;
  const kits::KitModel kit = kits::LoadKit(std::filesystem::path(FORM2FIT_SOURCE_DIR) / "kits" / "black-floss.json");
  geometry::RigidTransform X_a, X_b;
  const perception::Heightmap a = perception::ObjectHalf(sim::RenderObjectAlone(kit, 0, {0.2, 0.0, 0.3}, ws, {}, &X_a), ws);
  const perception::Heightmap b = perception::ObjectHalf(sim::RenderObjectAlone(kit, 0, {0.28, 0.08, 2.0}, ws, {}, &X_b), ws);
  const OrbView va = MakeOrbView(a, a.height > sim::kAloneObjectMinHeight, ws), vb = MakeOrbView(b, b.height > sim::kAloneObjectMinHeight, ws);
  ASSERT_GT(vb.keypoints.size(), 20u);
  const OrbMatch m = MatchOrb(vb, va);
  ASSERT_TRUE(m.valid);
  const geometry::RigidTransform X_est = planning::LiftToSpace(m.fit, X_a.translation().z() - X_b.translation().z()) * X_b;
  EXPECT_LT(AddError(ModelPoints(kit.objects[0]), X_est, X_a), 0.003);
  // The object is not symmetric: a half turn is far off.
  geometry::RigidTransform flipped = X_a * Eigen::AngleAxisd(M_PI, Eigen::Vector3d::UnitZ());
  EXPECT_GT(AddError(ModelPoints(kit.objects[0]), flipped, X_a), 0.02);
}

TEST(OrbPose, AnEmptyMaskHasNoFeaturesAndAWrongSizeIsAnError) {
  const geometry::Workspace ws;
  perception::Heightmap h;
  h.gray = cv::Mat::zeros(ws.rows(), ws.half_cols(), CV_8UC1);
  h.height = cv::Mat::zeros(ws.rows(), ws.half_cols(), CV_32FC1);
  const OrbView v = MakeOrbView(h, cv::Mat::zeros(ws.rows(), ws.half_cols(), CV_8UC1), ws);
  EXPECT_TRUE(v.keypoints.empty());
  EXPECT_FALSE(MatchOrb(v, v).valid);
  EXPECT_ANY_THROW(MakeOrbView(h, cv::Mat::zeros(3, 3, CV_8UC1), ws));
}

// add_auc.json, which scripts and DrawAddCurves read: kits by name with the three methods, the
// means, the paper's figures and the thresholds; a median without an estimate is null.
TEST(AddAucResult, WritesTheFileFormatScriptsRead) {
  AddAucResult r;
  KitAddAuc k;
  k.kit = "fruits";
  k.steps = 40;
  k.form2fit = {0.088, 1.0, 7.9, 3, {0.0, 0.5, 1.0}};
  k.orb_pe = {0.097, 0.5, std::nullopt, 0, {0.0, 0.9, 1.0}};
  k.form2fit_shape_fit = MethodAddAuc{0.091, 1.0, 3.6, 3, {0.0, 0.7, 1.0}};
  k.paper = PaperAddAuc("fruits");
  r.kits = {k};
  r.mean_form2fit = 0.088;
  r.mean_orb_pe = 0.097;
  r.mean_form2fit_shape_fit = 0.091;
  r.thresholds_m = {0.0, 0.05, 0.1};
  const Json j = r.ToJson();
  EXPECT_EQ(j.at("kits").at("fruits").at("steps"), 40);
  EXPECT_EQ(j.at("kits").at("fruits").at("form2fit").at("auc"), 0.088);
  EXPECT_TRUE(j.at("kits").at("fruits").at("orb_pe").at("add_median_mm").is_null());
  EXPECT_EQ(j.at("kits").at("fruits").at("form2fit_shape_fit").at("flips"), 3);
  EXPECT_EQ(j.at("kits").at("fruits").at("paper").at("form2fit"), 0.089);
  EXPECT_EQ(j.at("mean").at("form2fit_shape_fit"), 0.091);
  EXPECT_EQ(j.at("paper_mean").at("orb_pe"), 0.089);
  EXPECT_EQ(j.at("thresholds_m").size(), 3u);
  const cv::Mat curves = DrawAddCurves(j);
  EXPECT_EQ(curves.type(), CV_8UC3);
  r.mean_form2fit_shape_fit.reset();
  r.kits[0].form2fit_shape_fit.reset();
  EXPECT_FALSE(r.ToJson().at("mean").contains("form2fit_shape_fit"));
}

}  // namespace
}  // namespace form2fit::eval
