#include "form2fit/sim/ground_truth.h"

#include <mujoco/mujoco.h>

#include "form2fit/sim/raster.h"

namespace form2fit::sim {

cv::Mat ObjectLabelMap(const World& world, const geometry::Workspace& workspace) {
  // Orthographic view straight down: cell (row, col) has its centre at pixel (col, row), and the
  // highest surface (largest z, affine over a triangle) wins.
  ZBuffer<int32_t> zbuffer(workspace.cols(), workspace.rows(), -1);
  const mjModel* m = world.model();
  auto to_pixel = [&](const Eigen::Vector3d& p_W) {
    const Eigen::Vector2d rc = workspace.CellOf(p_W.head<2>());
    return Eigen::Vector2d(rc.y() - 0.5, rc.x() - 0.5);
  };
  ForEachVisibleTriangle(world, [&](const Eigen::Vector3d& a, const Eigen::Vector3d& b, const Eigen::Vector3d& c, int geom) {
    zbuffer.Triangle(to_pixel(a), to_pixel(b), to_pixel(c), a.z(), b.z(), c.z(), world.ObjectOfBody(m->geom_bodyid[geom]));
  });
  return zbuffer.values();
}

cv::Mat HeightmapLabelMap(const SimCamera& camera, const geometry::Workspace& workspace,
                          const perception::HeightmapOptions& options) {
  const perception::Heightmap hm = perception::ComputeHeightmap(camera.CaptureObjectLabels(), workspace, options);
  cv::Mat labels;
  hm.gray.convertTo(labels, CV_32SC1, 1.0, -1.0);
  return labels;
}

}  // namespace form2fit::sim
