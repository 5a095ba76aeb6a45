#pragma once
/// Ground truth that the simulator knows and a real robot does not: which object is on top in
/// each heightmap cell. Kept apart from anything learned or labelled from images: the data stage
/// measures its image-difference masks against it, never replaces them with it.

#include <opencv2/core.hpp>

#include "form2fit/geometry/workspace.h"
#include "form2fit/sim/world.h"

namespace form2fit::sim {

/// (rows x cols) CV_32SC1 on the workspace grid, rendered orthographically from above: the index
/// of the object whose surface is highest at each cell's centre, -1 where the table or a kit is.
cv::Mat ObjectLabelMap(const World& world, const geometry::Workspace& workspace);

}  // namespace form2fit::sim
