#pragma once
/// Software rendering of the cell's geoms, shared by the simulated camera (perspective) and the
/// ground-truth label maps (orthographic, on the heightmap grid): every visible geom as world-frame
/// triangles, and a z-buffer that keeps, per pixel, the triangle with the largest interpolated key.

#include <functional>

#include <Eigen/Core>
#include <opencv2/core.hpp>

#include "form2fit/sim/world.h"

namespace form2fit::sim {

/// Calls fn(a_W, b_W, c_W, geom) for every triangle of every visible geom (boxes, planes, mesh
/// hulls) at the world's current poses.
void ForEachVisibleTriangle(const World& world,
                            const std::function<void(const Eigen::Vector3d&, const Eigen::Vector3d&, const Eigen::Vector3d&, int)>& fn);

/// A z-buffer over a width x height pixel grid whose pixel (u, v) has its centre at (u, v).
/// Triangles come in pixel coordinates with one key per vertex; the key is interpolated affinely
/// and the largest key wins (1/depth for a perspective camera, height for a top-down map).
template <typename Value>
class ZBuffer {
 public:
  ZBuffer(int width, int height, Value empty);
  void Triangle(const Eigen::Vector2d& pa, const Eigen::Vector2d& pb, const Eigen::Vector2d& pc, double ka, double kb,
                double kc, Value value);
  /// (height x width) CV_32FC1: the winning key, -inf where nothing was drawn.
  const cv::Mat& keys() const { return keys_; }
  /// (height x width) values of the winning triangles.
  const cv::Mat& values() const { return values_; }

 private:
  cv::Mat keys_, values_;
};

}  // namespace form2fit::sim
