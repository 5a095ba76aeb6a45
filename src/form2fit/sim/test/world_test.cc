#include "form2fit/sim/world.h"

#include <gtest/gtest.h>
#include <mujoco/mujoco.h>

#include "form2fit/common/error.h"

#include "form2fit/sim/test/test_scenes.h"

namespace form2fit::sim {
namespace {

TEST(World, SeatedBlockRestsOnTheCavityFloorWithoutWarnings) {
  World world(testing::BlockScene(true));
  world.Settle();
  EXPECT_NEAR(world.ObjectPose(0).translation().z(), 0.008, 0.001);  // seat of the 12 mm deep cavity
  const auto [v, w] = world.ObjectSpeed(0);
  EXPECT_LT(v, world.options().rest_speed);
  EXPECT_EQ(world.WarningCount(), 0);
}

TEST(World, AnObjectOffTheTablesEdgeRestsOnTheFloorUnseen) {
  World world(testing::BlockScene(true));
  world.Settle();
  geometry::RigidTransform X = world.ObjectPose(0);
  X.translation() = Eigen::Vector3d(0.8, 0.0, 0.05);  // beyond the table's 0.6 m half-width
  world.SetObjectPose(0, X);
  world.Settle();
  const double z = world.ObjectPose(0).translation().z();
  EXPECT_GT(z, -kFloorDepth - 0.001);
  EXPECT_LT(z, -kFloorDepth + 0.05);
  EXPECT_EQ(world.WarningCount(), 0);
  // The floor is invisible: the camera and the label maps draw no geom of alpha 0 (raster.h).
  const int floor = mj_name2id(world.model(), mjOBJ_GEOM, "floor");
  ASSERT_GE(floor, 0);
  EXPECT_EQ(world.model()->geom_rgba[4 * floor + 3], 0.0f);
}

TEST(World, SameSeedGivesTheSameRunBitForBit) {
  auto run = [] {
    const auto kits = kits::LoadKits("fruits");
    Rng rng = MakeRng(3);
    World world(SampleScene(kits, geometry::Workspace(), SceneOptions{}, rng));
    testing::RunOracle(world, rng, 2 * world.num_objects());
    std::vector<double> q(world.data()->qpos, world.data()->qpos + world.model()->nq);
    return q;
  };
  EXPECT_EQ(run(), run());
}

TEST(Scene, LooseObjectsDoNotInterpenetrate) {
  for (const char* name : {"zoo-animals", "fruits", "deodorants"})
  for (uint64_t seed = 0; seed < 2; ++seed) {
    const auto kits = kits::LoadKits(name);
    Rng rng = MakeRng(seed);
    World world(SampleScene(kits, geometry::Workspace(), SceneOptions{}, rng));
    for (int i = 0; i < world.num_objects(); ++i) EXPECT_LT(world.Penetration(i), 1e-3) << name << " seed " << seed << " object " << i;
  }
}

TEST(Scene, RandomKitPosesStayInTheKitHalfWithinTheYawRange) {
  const auto kits = kits::LoadKits("tape-runner,tape-runner,black-floss,black-floss");
  const geometry::Workspace ws;
  for (uint64_t seed = 0; seed < 10; ++seed) {
    Rng rng = MakeRng(seed);
    const Scene s = SampleScene(kits, ws, SceneOptions{}, rng);
    for (size_t k = 0; k < kits.size(); ++k) {
      EXPECT_LE(std::fabs(s.X_WK[k].yaw), 120 * M_PI / 180 + 1e-12);
      const auto plate = geometry::BoundingBox(geometry::Transformed(kits[k].PlateOutline(), s.X_WK[k]));
      EXPECT_GE(plate.x_min, ws.kit_half().x_min);
      EXPECT_LE(plate.x_max, ws.kit_half().x_max);
      EXPECT_GE(plate.y_min, ws.kit_half().y_min);
      EXPECT_LE(plate.y_max, ws.kit_half().y_max);
    }
  }
}

TEST(Scene, GivenKitPoseOutsideTheHalfIsAnError) {
  SceneOptions opt;
  opt.kit_poses = {geometry::Pose2{0.1, 0, 0}};  // in the object half
  Rng rng = MakeRng(0);
  try {
    SampleScene({kits::LoadKit(testing::TestKit("rect"))}, geometry::Workspace(), opt, rng);
    FAIL();
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("kit 'rect': pose (100.0 mm, 0.0 mm, 0.0 deg) puts the plate outside the kit half"),
              std::string::npos)
        << e.what();
  }
}

TEST(Deodorants, UpperSlotsCannotBeFilledFirst) {
  const auto kits = kits::LoadKits("deodorants");
  SceneOptions opt;
  opt.random_kit_pose = false;
  Rng rng = MakeRng(0);
  World world(SampleScene(kits, geometry::Workspace(), opt, rng));
  world.Settle();
  SuctionTool tool(world);
  const kits::KitModel& kit = world.scene().kits[0];
  int upper = -1;
  for (size_t s = 0; s < kit.slots.size(); ++s)
    if (kit.slots[s].layer == 1) upper = int(s);
  ASSERT_GE(upper, 0);
  // Put object 0 straight into an upper slot while the lower layer is empty.
  const auto r = tool.Execute(OracleAction(world, 0, 0, upper));
  ASSERT_TRUE(r.suction_sealed);
  const auto v = JudgeAll(world)[0];
  EXPECT_FALSE(v.success) << "an upper deodorant has nothing to rest on";
  // Filling the lower layer first and then the upper one works (the oracle's order).
  World again(SampleScene(kits, geometry::Workspace(), opt, rng));
  EXPECT_DOUBLE_EQ(SuccessRate(testing::RunOracle(again, rng, 2 * again.num_objects())), 1.0);
}

TEST(Deodorants, AFlippedDeodorantDoesNotSeat) {
  // The cap end is domed and the base flat, so the paper's rule (a 180-degree flip is a failure)
  // is a physical fact here and not a coin toss on the markings.
  const auto kits = kits::LoadKits("deodorants");
  SceneOptions opt;
  opt.random_kit_pose = false;
  for (const bool flip : {false, true}) {
    Rng rng = MakeRng(3);
    World world(SampleScene(kits, geometry::Workspace(), opt, rng));
    world.Settle();
    SuctionTool tool(world);
    robot::PickPlaceAction a = OracleAction(world, 0, 0, 1);  // a lower slot
    if (flip) {
      // Half a turn more, about the slot's centre c: q' = c + R(pi) (q - c).
      const geometry::Pose2 X_WH = SlotPoseW(world.scene(), 0, 1);
      a.theta += M_PI;
      a.q_W.head<2>() = 2 * Eigen::Vector2d(X_WH.x, X_WH.y) - a.q_W.head<2>();
    }
    ASSERT_TRUE(tool.Execute(a).suction_sealed);
    const auto v = JudgeAll(world)[0];
    if (flip) {
      EXPECT_FALSE(v.success);
      EXPECT_GT(v.seat_error, v.seat_tolerance) << "a flipped deodorant rests on the cavity's wall";
    } else {
      EXPECT_TRUE(v.success) << "xy " << v.xy_error << " yaw " << v.yaw_error << " seat " << v.seat_error;
    }
  }
}

}  // namespace
}  // namespace form2fit::sim

namespace form2fit::sim {
namespace {

TEST(Scene, FixedKitPosesOfTheMultiKitSceneFitWithoutOverlap) {
  const auto kits = kits::LoadKits("tape-runner,tape-runner,black-floss,black-floss");
  const geometry::Workspace ws;
  const auto poses = FixedKitPoses(kits, ws);
  ASSERT_EQ(poses.size(), kits.size());
  geometry::PolygonSet occupied;
  for (size_t k = 0; k < kits.size(); ++k) {
    EXPECT_EQ(poses[k].yaw, 0.0);
    const auto plate = geometry::PolygonSet{geometry::Transformed(kits[k].PlateOutline(), poses[k])};
    const auto box = geometry::BoundingBox(plate);
    EXPECT_TRUE(ws.kit_half().Contains(geometry::Point2(box.x_min, box.y_min)) && ws.kit_half().Contains(geometry::Point2(box.x_max, box.y_max)));
    EXPECT_LT(geometry::Area(geometry::Intersection(plate, occupied)), 1e-9) << "kit " << k;
    occupied = geometry::Union(occupied, plate);
  }
}

TEST(Scene, TooManyKitsForTheHalfIsAnError) {
  const auto kits = kits::LoadKits("zoo-animals,zoo-animals,zoo-animals");
  try {
    FixedKitPoses(kits, geometry::Workspace());
    FAIL();
  } catch (const InputError& e) {
    EXPECT_EQ(std::string(e.what()), "kits: 3 kits do not fit side by side in the kit half");
  }
  Rng rng = MakeRng(0);
  try {
    SampleScene(kits, geometry::Workspace(), SceneOptions{}, rng);
    FAIL();
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("no free pose in the kit half"), std::string::npos) << e.what();
  }
}

}  // namespace
}  // namespace form2fit::sim
