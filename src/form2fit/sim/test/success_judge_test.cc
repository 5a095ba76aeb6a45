#include "form2fit/sim/success_judge.h"

#include <gtest/gtest.h>

#include <limits>
#include <memory>

#include <fmt/format.h>

#include "form2fit/common/error.h"
#include "form2fit/kits/kit_model.h"
#include "form2fit/sim/scene.h"

namespace form2fit::sim {
namespace {

/// Sink depths and tolerances are sums and products of millimetre values read from files.
constexpr double kArithmeticEps = 1e-12;
/// Objects start this far above where they rest (metres), so that nothing starts in contact.
constexpr double kDropHeight = 0.0005;
/// Turned this far about its centre (radians), the key's ends land on the rim, not in the cavity;
/// 8 and 10 degrees do the same, 6 slide in along the drafted walls.
constexpr double kRimTurn = -9 * M_PI / 180;
/// A settled object tilted by more than this still rests on the rim; seated ones tilt < 0.1 degrees.
constexpr double kRestingTilt = 2 * M_PI / 180;

/// Where the shallowest cavity of the library is: kit, slot and its sink depth.
struct Shallowest {
  std::string kit;
  int slot = -1;
  double sink_depth = std::numeric_limits<double>::infinity();
};

Shallowest FindShallowestCavity() {
  Shallowest best;
  for (const std::string& name : kits::ListKits()) {
    const kits::KitModel kit = kits::LoadKit(kits::ResolveKit(name));
    for (size_t s = 0; s < kit.slots.size(); ++s)
      if (SlotSinkDepth(kit, int(s)) < best.sink_depth) best = {name, int(s), SlotSinkDepth(kit, int(s))};
  }
  return best;
}

/// The shallowest cavity's kit at its fixed pose, holding only that cavity's object, seated.
std::unique_ptr<World> ShallowestKitWithItsObject(const Shallowest& where) {
  Scene s;
  s.kits = {kits::LoadKit(kits::ResolveKit(where.kit))};
  s.X_WK = FixedKitPoses(s.kits, s.workspace);
  SceneObject o;
  o.kit = 0;
  o.slot = where.slot;
  o.X_WO = SlotPoseW(s, 0, where.slot);
  o.z = SlotSeatZ(s, 0, where.slot) + kDropHeight;
  s.objects = {o};
  return std::make_unique<World>(s);
}

TEST(SuccessJudge, SeatToleranceIsTheSmallerOf2MmAndAQuarterOfTheSinkDepth) {
  const JudgeOptions opt;
  EXPECT_NEAR(SeatTolerance(opt, 0.006), 0.0015, kArithmeticEps);  // the key's cavity
  EXPECT_NEAR(SeatTolerance(opt, 0.007), 0.00175, kArithmeticEps);  // the hexnut's
  EXPECT_NEAR(SeatTolerance(opt, 0.008), 0.002, kArithmeticEps);   // the tools': both bounds meet
  EXPECT_NEAR(SeatTolerance(opt, 0.060), 0.002, kArithmeticEps);   // deep cavities: 2 mm
  EXPECT_NEAR(SeatTolerance(opt, 0), opt.max_seat_error, kArithmeticEps) << "a seat at the plate top has no rim";
}

TEST(SuccessJudge, UpperLayerToleranceUsesTheDepthDownToTheObjectsBelow) {
  // The deodorants' upper cavity is 30 mm deep, but its object rests on the lower deodorants'
  // tops (seat 10 + 38 = 48 mm in a 70 mm plate): it sinks 22 mm into the kit.
  const kits::KitModel kit = kits::LoadKit(kits::ResolveKit("deodorants"));
  JudgeOptions loose;
  loose.max_seat_error = 1;  // only the fraction binds
  for (size_t s = 0; s < kit.slots.size(); ++s) {
    const double expected = kit.slots[s].layer == 0 ? 0.060 : 0.022;
    EXPECT_NEAR(SlotSinkDepth(kit, int(s)), expected, kArithmeticEps) << "slot " << s;
    EXPECT_NEAR(SeatTolerance(loose, SlotSinkDepth(kit, int(s))), expected / 4, kArithmeticEps) << "slot " << s;
  }
}

TEST(SuccessJudge, ShallowestCavityOfTheLibraryIsTheKeys) {
  const Shallowest where = FindShallowestCavity();
  const kits::KitModel kit = kits::LoadKit(kits::ResolveKit(where.kit));
  EXPECT_EQ(where.kit, "novel-tools");
  EXPECT_EQ(kit.objects[kit.slots[where.slot].object].name, "key");
  EXPECT_NEAR(where.sink_depth, 0.006, kArithmeticEps);
}

TEST(SuccessJudge, ObjectSeatedInTheShallowestCavityPasses) {
  const Shallowest where = FindShallowestCavity();
  const auto world = ShallowestKitWithItsObject(where);
  world->Settle();
  EXPECT_EQ(world->WarningCount(), 0);
  const ObjectVerdict v = JudgeAll(*world)[0];
  EXPECT_TRUE(v.success) << "xy " << v.xy_error << " yaw " << v.yaw_error << " seat " << v.seat_error << " tilt " << v.tilt;
  EXPECT_NEAR(v.sink_depth, where.sink_depth, kArithmeticEps);
  EXPECT_NEAR(v.seat_tolerance, std::min(0.002, where.sink_depth / 4), kArithmeticEps);
}

TEST(SuccessJudge, ObjectWithOneEndOnTheRimOfTheShallowestCavityFails) {
  // The key, turned by kRimTurn about its centre and dropped flat from the plate top, comes to
  // rest with one end on the rim. Its centre stays within the xy and yaw limits, and it tilts
  // less than 5 degrees; only the seat tells that it is not in the cavity.
  const Shallowest where = FindShallowestCavity();
  const auto world = ShallowestKitWithItsObject(where);
  const kits::KitModel& kit = world->scene().kits[0];
  ASSERT_EQ(kit.objects[kit.slots[where.slot].object].name, "key") << "the pose below is the key's";
  const geometry::Pose2 X_WO = SlotPoseW(world->scene(), 0, where.slot) * geometry::Pose2{0, 0, kRimTurn};
  world->SetObjectPose(0, X_WO.ToTransform(SlotSeatZ(world->scene(), 0, where.slot) + where.sink_depth + kDropHeight));
  world->Settle();
  EXPECT_EQ(world->WarningCount(), 0);

  const JudgeOptions strict;
  const ObjectVerdict v = JudgeAll(*world, strict)[0];
  const std::string state = fmt::format("xy {:.2f} mm, yaw {:.2f} deg, seat {:.2f} mm (tolerance {:.2f}), tilt {:.2f} deg", v.xy_error * 1e3,
                                        v.yaw_error * 180 / M_PI, v.seat_error * 1e3, v.seat_tolerance * 1e3, v.tilt * 180 / M_PI);
  ASSERT_LE(v.xy_error, strict.max_xy_error) << state;
  ASSERT_LE(v.yaw_error, strict.max_yaw_error) << state;
  ASSERT_GT(v.tilt, kRestingTilt) << "the key must rest on the rim, tilted: " << state;
  EXPECT_FALSE(v.success) << state;
  EXPECT_GT(v.seat_error, v.seat_tolerance) << state;
  EXPECT_LT(v.tilt, strict.max_tilt) << "the seat alone must tell: " << state;
  EXPECT_NEAR(v.seat_tolerance, 0.0015, kArithmeticEps) << "a quarter of the key's 6 mm";

  // The rule before (within 4 mm of the seat, tilt under 8 degrees) took this for seated.
  JudgeOptions before;
  before.max_seat_error = 0.004;
  before.max_seat_fraction_of_depth = 1e9;  // no depth-relative bound
  before.max_tilt = 8 * M_PI / 180;
  EXPECT_TRUE(JudgeAll(*world, before)[0].success) << state;
}

TEST(SuccessJudge, NonPositiveThresholdsAreRejectedTogether) {
  const Shallowest where = FindShallowestCavity();
  const auto world = ShallowestKitWithItsObject(where);
  JudgeOptions bad;
  bad.max_seat_error = 0;
  bad.max_seat_fraction_of_depth = -0.5;
  try {
    JudgeAll(*world, bad);
    FAIL() << "expected InputError";
  } catch (const InputError& e) {
    EXPECT_EQ(std::string(e.what()),
              "judge: max_seat_error: must be > 0, got 0 mm; judge: max_seat_fraction_of_depth: must be > 0, got -0.5");
  }
}

}  // namespace
}  // namespace form2fit::sim
