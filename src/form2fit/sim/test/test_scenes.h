#pragma once
// Small scenes shared by the sim tests.

#include <filesystem>

#include "form2fit/kits/kit_model.h"
#include "form2fit/sim/policies.h"
#include "form2fit/sim/scene.h"
#include "form2fit/sim/success_judge.h"
#include "form2fit/sim/suction_tool.h"
#include "form2fit/sim/world.h"

namespace form2fit::sim::testing {

inline std::filesystem::path TestKit(const std::string& name) {
  return std::filesystem::path(FORM2FIT_SOURCE_DIR) / "testdata" / "kits" / (name + ".json");
}

/// The 60 x 30 x 25 mm block kit at (-0.2, 0, 0 deg); the block seated or loose at (0.2, 0, yaw).
inline Scene BlockScene(bool seated, double loose_yaw = 0) {
  Scene s;
  s.kits = {kits::LoadKit(TestKit("rect"))};
  s.X_WK = {geometry::Pose2{-0.2, 0, 0}};
  SceneObject o;
  o.kit = 0;
  o.slot = 0;
  if (seated) {
    o.X_WO = SlotPoseW(s, 0, 0);
    o.z = SlotSeatZ(s, 0, 0) + 0.0005;
  } else {
    o.X_WO = geometry::Pose2{0.2, 0, loose_yaw};
    o.z = 0.0005;
  }
  s.objects = {o};
  return s;
}

/// The oracle's actions on the world until it stops or `max_actions` were taken, then the
/// verdicts (a test's own loop on ground truth; the agent loop with a camera is eval/runner.h).
inline std::vector<ObjectVerdict> RunOracle(World& world, Rng& rng, int max_actions) {
  OraclePolicy oracle;
  SuctionTool tool(world);
  world.Settle();
  for (int a = 0; a < max_actions; ++a) {
    const auto action = oracle.Next(world, rng);
    if (!action) break;
    tool.Execute(*action);
  }
  return JudgeAll(world);
}

/// The oracle's mean success over seeded trials of `kits` at random kit poses (2 actions per object).
inline double OracleSuccessRate(const std::vector<kits::KitModel>& kits, int trials, uint64_t seed) {
  int ok = 0, n = 0;
  for (int t = 0; t < trials; ++t) {
    Rng rng = MakeRng(seed, uint64_t(t));
    World world(SampleScene(kits, geometry::Workspace(), SceneOptions{}, rng));
    const auto verdicts = RunOracle(world, rng, 2 * world.num_objects());
    for (const auto& v : verdicts) ok += v.success;
    n += int(verdicts.size());
  }
  return n ? double(ok) / n : 0.0;
}

}  // namespace form2fit::sim::testing
