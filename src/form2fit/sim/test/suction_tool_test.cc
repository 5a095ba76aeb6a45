#include "form2fit/sim/suction_tool.h"

#include <gtest/gtest.h>

#include "form2fit/sim/policies.h"
#include "form2fit/sim/success_judge.h"
#include "form2fit/sim/test/test_scenes.h"

namespace form2fit::sim {
namespace {

using testing::BlockScene;
/// The block's top is 25 mm above its bottom; loose, it rests on the table.
constexpr double kBlockTop = 0.025;

TEST(SuctionSeal, FlatTopOfAnObjectSeals) {
  World world(BlockScene(false));
  world.Settle();
  EXPECT_EQ(SuctionSeal(world, Eigen::Vector3d(0.2, 0, kBlockTop)), std::optional<int>(0));
}

TEST(SuctionSeal, EmptyTableAndKitPlateDoNotSeal) {
  World world(BlockScene(false));
  world.Settle();
  EXPECT_FALSE(SuctionSeal(world, Eigen::Vector3d(0.3, 0.2, 0)));       // bare table
  EXPECT_FALSE(SuctionSeal(world, Eigen::Vector3d(-0.2 + 0.045, 0, 0.02)));  // the kit's rim
}

TEST(SuctionSeal, CupOverTheObjectsEdgeDoesNotSeal) {
  World world(BlockScene(false));
  world.Settle();
  // 2 mm inside the 30 mm edge: part of the 4 mm radius cup hangs over the table.
  EXPECT_FALSE(SuctionSeal(world, Eigen::Vector3d(0.2 + 0.028, 0, kBlockTop)));
}

TEST(SuctionSeal, PointFarAboveTheSurfaceIsNotReached) {
  World world(BlockScene(false));
  world.Settle();
  EXPECT_FALSE(SuctionSeal(world, Eigen::Vector3d(0.2, 0, kBlockTop + 0.05)));
}

TEST(SuctionSeal, CoveredObjectDoesNotSeal) {
  // Two blocks: the second lies across the first's right end.
  Scene s = BlockScene(false);
  s.kits[0].slots.push_back(s.kits[0].slots[0]);
  SceneObject top = s.objects[0];
  top.slot = 1;
  top.X_WO = geometry::Pose2{0.2 + 0.02, 0, M_PI / 2};
  top.z = kBlockTop + 0.0005;
  s.objects.push_back(top);
  World world(s);
  world.Settle();
  ASSERT_GT(world.ObjectPose(1).translation().z(), 0.02) << "the top block must stay on the bottom one";
  // The bottom block's uncovered left end is flat and reachable, but something rests on it.
  EXPECT_FALSE(SuctionSeal(world, Eigen::Vector3d(0.2 - 0.02, 0, kBlockTop)));
  // The top block itself can be picked.
  EXPECT_EQ(SuctionSeal(world, Eigen::Vector3d(0.2 + 0.02, 0, 2 * kBlockTop)), std::optional<int>(1));
}

TEST(SuctionTool, FailedSealLeavesTheSceneAsItWas) {
  World world(BlockScene(false));
  world.Settle();
  const Eigen::Vector3d before = world.ObjectPose(0).translation();  // a copy: `auto` would be a view into the temporary pose
  SuctionTool tool(world);
  robot::PickPlaceAction a;
  a.p_W = Eigen::Vector3d(0.35, 0.2, 0);
  a.q_W = Eigen::Vector3d(-0.2, 0, 0);
  const auto r = tool.Execute(a);
  EXPECT_FALSE(r.suction_sealed);
  EXPECT_FALSE(r.released);
  EXPECT_LT((world.ObjectPose(0).translation() - before).norm(), 1e-6);
}

/// Places the loose block into its slot with the oracle's action altered by (dx, dtheta).
ObjectVerdict PlaceWithError(double dx, double dtheta) {
  World world(BlockScene(false, 0.3));
  world.Settle();
  robot::PickPlaceAction a = OracleAction(world, 0, 0, 0);
  // The extra turn is about the cup; move the cup so that the block's centre ends dx off the
  // slot centre s: q' = s + (dx, 0) + R(dtheta) (q - s).
  a.theta += dtheta;
  const Eigen::Vector2d s(-0.2, 0);
  a.q_W.head<2>() = s + Eigen::Vector2d(dx, 0) + Eigen::Rotation2Dd(dtheta) * (a.q_W.head<2>() - s);
  SuctionTool tool(world);
  const auto r = tool.Execute(a);
  EXPECT_TRUE(r.suction_sealed && r.released);
  return JudgeAll(world)[0];
}

TEST(SuctionTool, ExactPlaceSeatsTheBlock) {
  const ObjectVerdict v = PlaceWithError(0, 0);
  EXPECT_TRUE(v.success) << "xy " << v.xy_error << " yaw " << v.yaw_error << " seat " << v.seat_error;
}

TEST(SuctionTool, SlightlyMisalignedBlockSlidesInAlongTheDraftedWalls) {
  // 3 mm off and 6 degrees turned: the cavity floor has 1.5 mm clearance, the walls 4 mm draft.
  const ObjectVerdict v = PlaceWithError(0.003, 6 * M_PI / 180);
  EXPECT_TRUE(v.success) << "xy " << v.xy_error << " yaw " << v.yaw_error << " seat " << v.seat_error;
  EXPECT_LT(v.xy_error, 0.002);
}

TEST(SuctionTool, BlockTurned90DegreesRestsOnTheRim) {
  const ObjectVerdict v = PlaceWithError(0, M_PI / 2);
  EXPECT_FALSE(v.success);
  EXPECT_GT(v.seat_error, 0.005) << "a 60 mm block across a 33 mm wide cavity cannot reach the floor";
}

TEST(SuctionTool, BlockTurned180DegreesFitsItsSymmetricSlot) {
  const ObjectVerdict v = PlaceWithError(0, M_PI);
  EXPECT_TRUE(v.success) << "xy " << v.xy_error << " yaw " << v.yaw_error << " seat " << v.seat_error;
}

}  // namespace
}  // namespace form2fit::sim
