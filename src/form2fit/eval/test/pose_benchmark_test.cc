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

}  // namespace
}  // namespace form2fit::eval
