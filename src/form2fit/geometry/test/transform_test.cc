#include "form2fit/geometry/transform.h"

#include <cmath>
#include <string>

#include <gtest/gtest.h>

#include "form2fit/common/error.h"

namespace form2fit::geometry {
namespace {

// Double arithmetic on metre- and radian-sized values: errors stay near 1e-15.
constexpr double kTol = 1e-12;

TEST(Pose2, InverseComposesToIdentity) {
  const Pose2 X_AB{0.3, -0.2, 2.5};
  for (const Pose2& I : {X_AB * X_AB.Inverse(), X_AB.Inverse() * X_AB}) {
    EXPECT_NEAR(I.x, 0, kTol);
    EXPECT_NEAR(I.y, 0, kTol);
    EXPECT_NEAR(I.yaw, 0, kTol);
  }
}

TEST(Pose2, CompositionAppliesRightOperandFirst) {
  const Pose2 X_WA{1, 0, M_PI / 2};
  const Pose2 X_AB{1, 0, 0};
  const Point2 p_W = (X_WA * X_AB) * Point2(0, 0);
  EXPECT_NEAR(p_W.x(), 1, kTol);  // B's origin is 1 m along A's x axis, which points along W's +y
  EXPECT_NEAR(p_W.y(), 1, kTol);
  const Point2 q_W = X_WA * (X_AB * Point2(0.2, 0.1));
  const Point2 r_W = (X_WA * X_AB) * Point2(0.2, 0.1);
  EXPECT_NEAR((q_W - r_W).norm(), 0, kTol);
}

TEST(Pose2, ToTransformMatchesPlanarAction) {
  const Pose2 X{0.1, 0.2, -0.7};
  const RigidTransform T = X.ToTransform(0.05);
  const Eigen::Vector3d p = T * Eigen::Vector3d(0.3, -0.4, 0);
  const Point2 q = X * Point2(0.3, -0.4);
  EXPECT_NEAR(p.x(), q.x(), kTol);
  EXPECT_NEAR(p.y(), q.y(), kTol);
  EXPECT_NEAR(p.z(), 0.05, kTol);
  EXPECT_NEAR(YawOf(T), -0.7, kTol);
}

TEST(WrapAngle, MapsIntoHalfOpenInterval) {
  EXPECT_NEAR(WrapAngle(3 * M_PI), M_PI, kTol);
  EXPECT_NEAR(WrapAngle(-M_PI), M_PI, kTol);
  EXPECT_NEAR(WrapAngle(2 * M_PI + 0.1), 0.1, kTol);
}

TEST(NearestEquivalentTurn, PicksTheSymmetricTurnClosestToTheGivenOne) {
  // A hexagon (order 6) that needs 100 degrees seats at 40 and -20 too; nearest -30: -20.
  EXPECT_NEAR(NearestEquivalentTurn(100 * M_PI / 180, -30 * M_PI / 180, 6), -20 * M_PI / 180, kTol);
  // Across the wrap: needed 170, near -175 under a half-turn symmetry: -10 is 165 away, 170 only 15.
  EXPECT_NEAR(NearestEquivalentTurn(170 * M_PI / 180, -175 * M_PI / 180, 2), 170 * M_PI / 180, kTol);
  EXPECT_NEAR(NearestEquivalentTurn(0.3, 2.0, 1), 0.3, kTol);  // no symmetry: the turn itself
  EXPECT_NEAR(NearestEquivalentTurn(0.3, 2.0, 0), 2.0, kTol);  // any turn seats
}

TEST(YawErrorModuloSymmetry, Order2TreatsHalfTurnAsZeroError) {
  EXPECT_NEAR(YawErrorModuloSymmetry(0.0, M_PI, 2), 0, kTol);
  EXPECT_NEAR(YawErrorModuloSymmetry(0.1, M_PI, 2), 0.1, kTol);
  EXPECT_NEAR(YawErrorModuloSymmetry(0.0, M_PI, 1), M_PI, kTol);
}

TEST(YawErrorModuloSymmetry, Order4ErrorIsAtMostEighthTurnAndOrder0IsZero) {
  EXPECT_NEAR(YawErrorModuloSymmetry(0.0, M_PI / 2 + 0.05, 4), 0.05, kTol);
  EXPECT_NEAR(YawErrorModuloSymmetry(0.0, M_PI / 4, 4), M_PI / 4, kTol);
  EXPECT_EQ(YawErrorModuloSymmetry(0.3, 2.0, 0), 0.0);
}

/// What RigidTransformFromJson says about `json` as c.json's X_WC ("" when it accepts it).
std::string MessageOf(const Json& json) {
  try {
    RigidTransformFromJson(JsonField(json, "c.json", "X_WC"));
  } catch (const InputError& e) {
    return e.what();
  }
  return "";
}
bool StartsWith(const std::string& text, const std::string& prefix) { return text.rfind(prefix, 0) == 0; }

TEST(RigidTransform, JsonRoundTripIsExact) {
  RigidTransform X = RigidTransform::Identity();
  X.linear() = Eigen::AngleAxisd(0.7, Eigen::Vector3d(1, 2, 3).normalized()).toRotationMatrix();
  X.translation() = Eigen::Vector3d(0.1, -0.25, 1.0 / 3.0);
  const Json json = Json::parse(ToJson(X).dump());
  ASSERT_EQ(json["rotation"].size(), 3u);
  EXPECT_EQ(json["rotation"][1][2].get<double>(), X.linear()(1, 2));  // rows, not columns
  const RigidTransform back = RigidTransformFromJson(JsonField(json, "pose.json", "X_WC"));
  EXPECT_EQ(back.matrix(), X.matrix());
}

TEST(RigidTransform, JsonRejectsNonOrthonormalAndReflection) {
  Json json = ToJson(RigidTransform(RigidTransform::Identity()));
  json["rotation"][0][0] = 1.01;
  EXPECT_PRED2(StartsWith, MessageOf(json), "c.json: X_WC.rotation: must be orthonormal");
  json["rotation"][0][0] = -1.0;  // orthonormal, but a reflection
  EXPECT_PRED2(StartsWith, MessageOf(json), "c.json: X_WC.rotation: must have determinant +1");
  json = ToJson(RigidTransform(RigidTransform::Identity()));
  json["translation"] = Json{1, 2};
  EXPECT_PRED2(StartsWith, MessageOf(json), "c.json: X_WC.translation: must have 3 entries, got 2");
}

}  // namespace
}  // namespace form2fit::geometry
