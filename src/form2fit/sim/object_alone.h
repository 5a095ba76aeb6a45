#pragma once
/// One object alone in the cell: the pictures ORB-PE's canonical views and the t-SNE figure's
/// panels are made of.

#include "form2fit/geometry/transform.h"
#include "form2fit/geometry/workspace.h"
#include "form2fit/kits/kit_model.h"
#include "form2fit/perception/heightmap.h"
#include "form2fit/sim/sim_camera.h"

namespace form2fit::sim {

/// Heights above this (metres) are the object in a RenderObjectAlone heightmap's object half.
inline constexpr double kAloneObjectMinHeight = 0.002;

/// A heightmap on `ws` of one object of `kit` (type index `object_type`) alone on the table at
/// X_WO (the kit empty at its collection pose), settled; X_WO_settled receives its pose after
/// settling. @throws InputError if the kit has no slot for the type.
perception::Heightmap RenderObjectAlone(const kits::KitModel& kit, int object_type, const geometry::Pose2& X_WO,
                                        const geometry::Workspace& ws, const SimCameraOptions& camera = {},
                                        geometry::RigidTransform* X_WO_settled = nullptr);

}  // namespace form2fit::sim
