#include "form2fit/sim/object_alone.h"

#include <fmt/format.h>

#include "form2fit/common/error.h"
#include "form2fit/common/random.h"
#include "form2fit/sim/scene.h"
#include "form2fit/sim/world.h"

namespace form2fit::sim {

perception::Heightmap RenderObjectAlone(const kits::KitModel& kit, int object_type, const geometry::Pose2& X_WO,
                                        const geometry::Workspace& ws, const SimCameraOptions& camera_options,
                                        geometry::RigidTransform* X_WO_settled) {
  int slot = -1;
  for (size_t s = 0; s < kit.slots.size() && slot < 0; ++s)
    if (kit.slots[s].object == object_type) slot = static_cast<int>(s);
  if (slot < 0) throw InputError(fmt::format("{}: object type {} has no slot", kit.name, object_type));
  Rng rng = MakeRng(0, 0);
  SceneOptions so;
  so.random_kit_pose = false;
  so.objects_seated = true;
  Scene scene = SampleScene({kit}, ws, so, rng);
  SceneObject o;
  o.kit = 0;
  o.slot = slot;
  o.X_WO = X_WO;
  o.z = 0.0005;
  scene.objects = {o};
  World world(scene);
  world.Settle();
  SimCamera camera(world, camera_options, 0);
  if (X_WO_settled) *X_WO_settled = world.ObjectPose(0);
  return perception::ComputeHeightmap(camera.Capture(), ws);
}

}  // namespace form2fit::sim
