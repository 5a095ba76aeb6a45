#include "form2fit/sim/raster.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <mujoco/mujoco.h>

namespace form2fit::sim {

void ForEachVisibleTriangle(const World& world,
                            const std::function<void(const Eigen::Vector3d&, const Eigen::Vector3d&, const Eigen::Vector3d&, int)>& fn) {
  const mjModel* m = world.model();
  const mjData* d = world.data();
  for (int gi = 0; gi < m->ngeom; ++gi) {
    if (m->geom_rgba[4 * gi + 3] <= 0) continue;
    Eigen::Matrix3d R;
    for (int r = 0; r < 3; ++r)
      for (int c = 0; c < 3; ++c) R(r, c) = d->geom_xmat[9 * gi + 3 * r + c];
    const Eigen::Vector3d t(d->geom_xpos[3 * gi], d->geom_xpos[3 * gi + 1], d->geom_xpos[3 * gi + 2]);
    auto to_w = [&](double x, double y, double z) { return Eigen::Vector3d(R * Eigen::Vector3d(x, y, z) + t); };
    switch (m->geom_type[gi]) {
      case mjGEOM_PLANE: {
        const double sx = m->geom_size[3 * gi], sy = m->geom_size[3 * gi + 1];
        const Eigen::Vector3d a = to_w(-sx, -sy, 0), b = to_w(sx, -sy, 0), c = to_w(sx, sy, 0), e = to_w(-sx, sy, 0);
        fn(a, b, c, gi);
        fn(a, c, e, gi);
        break;
      }
      case mjGEOM_BOX: {
        const double* s = m->geom_size + 3 * gi;
        Eigen::Vector3d v[8];
        for (int k = 0; k < 8; ++k) v[k] = to_w((k & 1 ? 1 : -1) * s[0], (k & 2 ? 1 : -1) * s[1], (k & 4 ? 1 : -1) * s[2]);
        static const int kFaces[12][3] = {{0, 1, 3}, {0, 3, 2}, {4, 5, 7}, {4, 7, 6}, {0, 1, 5}, {0, 5, 4},
                                          {2, 3, 7}, {2, 7, 6}, {0, 2, 6}, {0, 6, 4}, {1, 3, 7}, {1, 7, 5}};
        for (const auto& f : kFaces) fn(v[f[0]], v[f[1]], v[f[2]], gi);
        break;
      }
      case mjGEOM_MESH: {
        const int mesh = m->geom_dataid[gi];
        const float* vert = m->mesh_vert + 3 * m->mesh_vertadr[mesh];
        const int* face = m->mesh_face + 3 * m->mesh_faceadr[mesh];
        for (int f = 0; f < m->mesh_facenum[mesh]; ++f) {
          const float* a = vert + 3 * face[3 * f];
          const float* b = vert + 3 * face[3 * f + 1];
          const float* c = vert + 3 * face[3 * f + 2];
          fn(to_w(a[0], a[1], a[2]), to_w(b[0], b[1], b[2]), to_w(c[0], c[1], c[2]), gi);
        }
        break;
      }
      default:
        break;  // the cell builds only planes, boxes and meshes
    }
  }
}

template <typename Value>
ZBuffer<Value>::ZBuffer(int width, int height, Value empty)
    : keys_(height, width, CV_32FC1, cv::Scalar(-std::numeric_limits<float>::infinity())),
      values_(height, width, cv::DataType<Value>::type, cv::Scalar(empty)) {}

template <typename Value>
void ZBuffer<Value>::Triangle(const Eigen::Vector2d& pa, const Eigen::Vector2d& pb, const Eigen::Vector2d& pc, double ka, double kb,
                              double kc, Value value) {
  const double area = (pb.x() - pa.x()) * (pc.y() - pa.y()) - (pc.x() - pa.x()) * (pb.y() - pa.y());
  if (std::fabs(area) < 1e-12) return;
  const int u0 = std::max(0, int(std::ceil(std::min({pa.x(), pb.x(), pc.x()}))));
  const int u1 = std::min(keys_.cols - 1, int(std::floor(std::max({pa.x(), pb.x(), pc.x()}))));
  const int v0 = std::max(0, int(std::ceil(std::min({pa.y(), pb.y(), pc.y()}))));
  const int v1 = std::min(keys_.rows - 1, int(std::floor(std::max({pa.y(), pb.y(), pc.y()}))));
  if (u0 > u1 || v0 > v1) return;
  const double inv = 1 / area;
  for (int v = v0; v <= v1; ++v) {
    float* krow = keys_.ptr<float>(v);
    Value* vrow = values_.ptr<Value>(v);
    for (int u = u0; u <= u1; ++u) {
      // Barycentric weights via edge functions; a small epsilon closes seams between triangles.
      const double w0 = ((pb.x() - u) * (pc.y() - v) - (pc.x() - u) * (pb.y() - v)) * inv;
      const double w1 = ((pc.x() - u) * (pa.y() - v) - (pa.x() - u) * (pc.y() - v)) * inv;
      const double w2 = 1 - w0 - w1;
      if (w0 < -1e-9 || w1 < -1e-9 || w2 < -1e-9) continue;
      const float key = float(w0 * ka + w1 * kb + w2 * kc);
      if (key > krow[u]) {
        krow[u] = key;
        vrow[u] = value;
      }
    }
  }
}

template class ZBuffer<uint8_t>;
template class ZBuffer<int32_t>;

}  // namespace form2fit::sim
