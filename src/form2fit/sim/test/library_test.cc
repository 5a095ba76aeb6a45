// Claims about every kit in the library (kits/): it loads, its objects fit their own cavities and
// do not fit turned by 90 degrees. (The oracle filling every kit through the agent loop, and random
// failing, are claims of eval/test/runner_test.cc.)

#include <gtest/gtest.h>

#include "form2fit/kits/kit_model.h"
#include "form2fit/sim/scene.h"
#include "form2fit/sim/success_judge.h"
#include "form2fit/sim/world.h"

namespace form2fit::sim {
namespace {

namespace g = geometry;
/// Areas below 0.01 mm^2 are Clipper rounding, not overlap.
constexpr double kAreaEps = 1e-8;
/// A seated object rests MuJoCo's 0.2 mm contact margin above its seat; 0.5 mm more is a wall.
constexpr double kSeatedError = 0.0005;

class LibraryKit : public ::testing::TestWithParam<std::string> {};

TEST_P(LibraryKit, ObjectsFitTheirCavitiesWithClearance) {
  const kits::KitModel kit = kits::LoadKit(kits::ResolveKit(GetParam()));
  for (size_t s = 0; s < kit.slots.size(); ++s) {
    const auto placed = g::Transformed(kit.objects[kit.slots[s].object].footprint, kit.slots[s].X_KH);
    // With 90% of the clearance added, the footprint still lies inside the cavity floor.
    EXPECT_LT(g::Area(g::Difference(g::Offset(placed, 0.9 * kit.clearance), kit.CavityFloorOutline(int(s)))), kAreaEps)
        << GetParam() << " slot " << s;
  }
}

TEST_P(LibraryKit, ObjectsTurned90DegreesCannotReachTheFloorUnlessSymmetric) {
  // The floor outline is the narrowest part of a drafted cavity: an object that does not fit it
  // cannot be seated (the physical version of this claim is in suction_tool_test.cc).
  const kits::KitModel kit = kits::LoadKit(kits::ResolveKit(GetParam()));
  for (size_t s = 0; s < kit.slots.size(); ++s) {
    const kits::ObjectModel& o = kit.objects[kit.slots[s].object];
    if (o.outline_symmetry == 0 || o.outline_symmetry % 4 == 0) continue;  // discs, squares, crosses
    g::Pose2 turned = kit.slots[s].X_KH;
    turned.yaw += M_PI / 2;
    const double outside = g::Area(g::Difference(g::Transformed(o.footprint, turned), kit.CavityFloorOutline(int(s))));
    EXPECT_GT(outside, 1e-6) << GetParam() << " slot " << s << " (" << o.name << "): more than 1 mm^2 must stick out";
  }
}

TEST_P(LibraryKit, SeatedObjectsRestOnTheirSeats) {
  // Objects put into their slots and settled must pass the strict judge (min(2 mm, depth / 4) of
  // the seat, 5 degrees): a collision piece that bridges a concavity deeper than the clearance
  // holds its object up on the drafted walls.
  SceneOptions opt;
  opt.objects_seated = true;
  opt.random_kit_pose = false;
  Rng rng = MakeRng(0);
  World world(SampleScene(kits::LoadKits(GetParam()), g::Workspace(), opt, rng));
  world.Settle();
  const auto verdicts = JudgeAll(world);
  for (int i = 0; i < world.num_objects(); ++i) {
    const ObjectVerdict& v = verdicts[i];
    EXPECT_TRUE(v.success) << GetParam() << " object " << i << " (" << world.object_type_key(i) << "): seat " << v.seat_error * 1e3
                           << " mm (tolerance " << v.seat_tolerance * 1e3 << "), tilt " << v.tilt * 180 / M_PI << " deg";
    EXPECT_LT(std::fabs(v.seat_error), kSeatedError) << GetParam() << " object " << i << " (" << world.object_type_key(i) << ")";
  }
}

INSTANTIATE_TEST_SUITE_P(Kits, LibraryKit, ::testing::ValuesIn(kits::ListKits()), [](const auto& info) {
  std::string name = info.param;
  for (char& c : name)
    if (!std::isalnum(static_cast<unsigned char>(c))) c = '_';
  return name;
});

TEST(Library, HasThePapersTrainingKitsAndFourNovelKits) {
  const auto names = kits::ListKits();
  for (const char* k : {"tape-runner", "black-floss", "fruits", "deodorants", "zoo-animals"})
    EXPECT_NE(std::find(names.begin(), names.end(), k), names.end()) << k;
  EXPECT_GE(std::count_if(names.begin(), names.end(), [](const std::string& n) { return n.rfind("novel-", 0) == 0; }), 4);
  const kits::KitModel zoo = kits::LoadKit(kits::ResolveKit("zoo-animals"));
  EXPECT_EQ(zoo.slots.size(), 7u);
  EXPECT_EQ(zoo.train_slots.size(), 5u);
}

}  // namespace
}  // namespace form2fit::sim
