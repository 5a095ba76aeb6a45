#pragma once
// Small scenes shared by the sim tests.

#include <filesystem>

#include "form2fit/sim/kit_model.h"
#include "form2fit/sim/scene.h"
#include "form2fit/sim/world.h"

namespace form2fit::sim::testing {

inline std::filesystem::path TestKit(const std::string& name) {
  return std::filesystem::path(FORM2FIT_SOURCE_DIR) / "testdata" / "kits" / (name + ".json");
}

/// The 60 x 30 x 25 mm block kit at (-0.2, 0, 0 deg); the block seated or loose at (0.2, 0, yaw).
inline Scene BlockScene(bool seated, double loose_yaw = 0) {
  Scene s;
  s.kits = {LoadKit(TestKit("rect"))};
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

}  // namespace form2fit::sim::testing
