#pragma once
/// Ground truth that the simulator knows and a real robot does not: which object is on top in
/// each heightmap cell. Kept apart from anything learned or labelled from images: the data stage
/// measures its image-difference masks against it, never replaces them with it.

#include <opencv2/core.hpp>

#include "form2fit/geometry/workspace.h"
#include "form2fit/perception/heightmap.h"
#include "form2fit/sim/sim_camera.h"
#include "form2fit/sim/world.h"

namespace form2fit::sim {

/// (rows x cols) CV_32SC1 on the workspace grid, rendered orthographically from above: the index
/// of the object whose surface is highest at each cell's centre, -1 where the table or a kit is.
cv::Mat ObjectLabelMap(const World& world, const geometry::Workspace& workspace);

/// (rows x cols) CV_32SC1: which object each cell of the camera's heightmap shows, -1 for none.
/// The camera's view of object labels (SimCamera::CaptureObjectLabels) binned into cells by
/// ComputeHeightmap itself: the label of the highest point in each cell, occlusion shadows filled
/// like the heights. So a cell an object only partly covers counts as the object's wherever its
/// top is what the heightmap measures there; ObjectLabelMap, sampled at cell centres, does not.
/// This is the segmentation the image-difference masks are measured against.
cv::Mat HeightmapLabelMap(const SimCamera& camera, const geometry::Workspace& workspace,
                          const perception::HeightmapOptions& options = {});

}  // namespace form2fit::sim
