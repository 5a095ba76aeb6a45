#include "form2fit/sim/sim_camera.h"

#include <algorithm>
#include <cmath>

#include <fmt/format.h>

#include "form2fit/common/error.h"

namespace form2fit::sim {
namespace {
namespace g = geometry;
/// Triangles closer than this to the camera plane (metres) are not drawn (nothing gets that close).
constexpr double kNearPlane = 0.05;

struct Raster {
  const perception::PinholeCamera& cam;
  cv::Mat& depth;      // CV_32F, +inf where empty
  cv::Mat& intensity;  // CV_8U

  // Draws one triangle given in camera coordinates with a flat intensity.
  void Triangle(const Eigen::Vector3d& a, const Eigen::Vector3d& b, const Eigen::Vector3d& c, uint8_t gray) {
    if (a.z() < kNearPlane || b.z() < kNearPlane || c.z() < kNearPlane) return;
    const Eigen::Vector2d pa = cam.Project(a), pb = cam.Project(b), pc = cam.Project(c);
    const double area = (pb.x() - pa.x()) * (pc.y() - pa.y()) - (pc.x() - pa.x()) * (pb.y() - pa.y());
    if (std::fabs(area) < 1e-12) return;
    const int u0 = std::max(0, int(std::ceil(std::min({pa.x(), pb.x(), pc.x()}))));
    const int u1 = std::min(cam.width - 1, int(std::floor(std::max({pa.x(), pb.x(), pc.x()}))));
    const int v0 = std::max(0, int(std::ceil(std::min({pa.y(), pb.y(), pc.y()}))));
    const int v1 = std::min(cam.height - 1, int(std::floor(std::max({pa.y(), pb.y(), pc.y()}))));
    if (u0 > u1 || v0 > v1) return;
    // Perspective-correct depth: 1/z is affine in screen space.
    const double iza = 1 / a.z(), izb = 1 / b.z(), izc = 1 / c.z();
    const double inv = 1 / area;
    for (int v = v0; v <= v1; ++v) {
      float* drow = depth.ptr<float>(v);
      uint8_t* irow = intensity.ptr<uint8_t>(v);
      for (int u = u0; u <= u1; ++u) {
        // Barycentric weights via edge functions; a small epsilon closes seams between triangles.
        const double w0 = ((pb.x() - u) * (pc.y() - v) - (pc.x() - u) * (pb.y() - v)) * inv;
        const double w1 = ((pc.x() - u) * (pa.y() - v) - (pa.x() - u) * (pc.y() - v)) * inv;
        const double w2 = 1 - w0 - w1;
        if (w0 < -1e-9 || w1 < -1e-9 || w2 < -1e-9) continue;
        const float z = float(1 / (w0 * iza + w1 * izb + w2 * izc));
        if (z < drow[u]) {
          drow[u] = z;
          irow[u] = gray;
        }
      }
    }
  }
};

uint8_t GrayOf(const float* rgba) { return uint8_t(std::clamp(std::lround(rgba[0] * 255.0), 0L, 255L)); }

}  // namespace

g::RigidTransform OverheadCameraPose(double height) {
  g::RigidTransform X = g::RigidTransform::Identity();
  X.linear() = Eigen::Vector3d(1, -1, -1).asDiagonal();
  X.translation() = Eigen::Vector3d(0, 0, height);
  return X;
}

SimCamera::SimCamera(const World& world, const SimCameraOptions& options, uint64_t seed)
    : world_(world), options_(options), X_WC_(options.X_WC), rng_(MakeRng(seed, 0xCA3E7A)) {
  options_.intrinsics.Validate("camera");
  const double z = options.X_WC.translation().z();
  if (!(z > 0.2)) throw InputError(fmt::format("camera: X_WC.translation: the camera must be above 0.2 m, got z = {}", z));
  if (!(options.depth_noise >= 0 && options.depth_noise < 0.05))
    throw InputError(fmt::format("camera: depth_noise: must be in [0, 0.05) m, got {}", options.depth_noise));
  if (!(options.dropout >= 0 && options.dropout < 1))
    throw InputError(fmt::format("camera: dropout: must be in [0, 1), got {}", options.dropout));
  if (!(options.intensity_noise >= 0 && options.intensity_noise < 100))
    throw InputError(fmt::format("camera: intensity_noise: must be in [0, 100), got {}", options.intensity_noise));
}

perception::RgbdFrame SimCamera::Capture() {
  const perception::PinholeCamera& cam = options_.intrinsics;
  perception::RgbdFrame frame;
  frame.camera = cam;
  frame.X_WC = X_WC_;
  cv::Mat depth(cam.height, cam.width, CV_32FC1, cv::Scalar(std::numeric_limits<float>::infinity()));
  cv::Mat intensity(cam.height, cam.width, CV_8UC1, cv::Scalar(0));
  Raster raster{cam, depth, intensity};
  const g::RigidTransform X_CW = X_WC_.inverse();
  const mjModel* m = world_.model();
  const mjData* d = world_.data();
  for (int gi = 0; gi < m->ngeom; ++gi) {
    if (m->geom_rgba[4 * gi + 3] <= 0) continue;
    const uint8_t gray = GrayOf(m->geom_rgba + 4 * gi);
    Eigen::Matrix3d R;
    for (int r = 0; r < 3; ++r)
      for (int c = 0; c < 3; ++c) R(r, c) = d->geom_xmat[9 * gi + 3 * r + c];
    const Eigen::Vector3d t(d->geom_xpos[3 * gi], d->geom_xpos[3 * gi + 1], d->geom_xpos[3 * gi + 2]);
    const Eigen::Matrix3d R_CG = X_CW.linear() * R;
    const Eigen::Vector3d t_CG = X_CW.linear() * t + X_CW.translation();
    auto to_c = [&](double x, double y, double z) { return Eigen::Vector3d(R_CG * Eigen::Vector3d(x, y, z) + t_CG); };
    switch (m->geom_type[gi]) {
      case mjGEOM_PLANE: {
        const double sx = m->geom_size[3 * gi], sy = m->geom_size[3 * gi + 1];
        const Eigen::Vector3d a = to_c(-sx, -sy, 0), b = to_c(sx, -sy, 0), c = to_c(sx, sy, 0), e = to_c(-sx, sy, 0);
        raster.Triangle(a, b, c, gray);
        raster.Triangle(a, c, e, gray);
        break;
      }
      case mjGEOM_BOX: {
        const double* s = m->geom_size + 3 * gi;
        Eigen::Vector3d v[8];
        for (int k = 0; k < 8; ++k) v[k] = to_c((k & 1 ? 1 : -1) * s[0], (k & 2 ? 1 : -1) * s[1], (k & 4 ? 1 : -1) * s[2]);
        static const int kFaces[12][3] = {{0, 1, 3}, {0, 3, 2}, {4, 5, 7}, {4, 7, 6}, {0, 1, 5}, {0, 5, 4},
                                          {2, 3, 7}, {2, 7, 6}, {0, 2, 6}, {0, 6, 4}, {1, 3, 7}, {1, 7, 5}};
        for (const auto& f : kFaces) raster.Triangle(v[f[0]], v[f[1]], v[f[2]], gray);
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
          raster.Triangle(to_c(a[0], a[1], a[2]), to_c(b[0], b[1], b[2]), to_c(c[0], c[1], c[2]), gray);
        }
        break;
      }
      default:
        break;  // the cell builds only planes, boxes and meshes
    }
  }
  // Sensor model: empty pixels and dropouts read 0; noise on the rest.
  const bool noisy = options_.depth_noise > 0 || options_.dropout > 0 || options_.intensity_noise > 0;
  for (int v = 0; v < cam.height; ++v) {
    float* drow = depth.ptr<float>(v);
    uint8_t* irow = intensity.ptr<uint8_t>(v);
    for (int u = 0; u < cam.width; ++u) {
      if (!std::isfinite(drow[u])) {
        drow[u] = 0;
        continue;
      }
      if (!noisy) continue;
      if (options_.dropout > 0 && Uniform(rng_, 0, 1) < options_.dropout) {
        drow[u] = 0;
        continue;
      }
      drow[u] = std::max(0.0f, drow[u] + float(Gaussian(rng_, options_.depth_noise)));
      if (options_.intensity_noise > 0)
        irow[u] = uint8_t(std::clamp(irow[u] + Gaussian(rng_, options_.intensity_noise), 0.0, 255.0));
    }
  }
  frame.depth = depth;
  frame.intensity = intensity;
  return frame;
}

}  // namespace form2fit::sim
