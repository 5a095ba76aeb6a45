#include "form2fit/sim/sim_camera.h"

#include <algorithm>
#include <cmath>
#include <functional>

#include <fmt/format.h>
#include <mujoco/mujoco.h>

#include "form2fit/common/error.h"
#include "form2fit/sim/raster.h"

namespace form2fit::sim {
namespace {
namespace g = geometry;
/// Triangles closer than this to the camera plane (metres) are not drawn (nothing gets that close).
constexpr double kNearPlane = 0.05;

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
  options_.sensor.Validate("sensor " + options_.sensor.name);
  // The calibration error pivots where the optical axis meets the table: a calibration against
  // the table pins the cell there best.
  const Eigen::Vector3d axis = X_WC_.linear().col(2);
  Eigen::Vector3d pivot = X_WC_.translation();
  if (axis.z() < -1e-6) pivot += axis * (-X_WC_.translation().z() / axis.z());
  Rng calibration = MakeRng(seed, 0xCA1B);
  X_err_ = perception::DrawExtrinsicError(options_.sensor, pivot, calibration);
  believed_X_WC_ = X_err_ * X_WC_;
}

perception::RgbdFrame SimCamera::Render(const std::function<uint8_t(int geom)>& value_of_geom) const {
  const perception::PinholeCamera& cam = options_.intrinsics;
  perception::RgbdFrame frame;
  frame.camera = cam;
  frame.X_WC = believed_X_WC_;
  // Perspective z-buffer: 1/z is affine in screen space, and the nearest point has the largest 1/z.
  ZBuffer<uint8_t> zbuffer(cam.width, cam.height, 0);
  const g::RigidTransform X_CW = X_WC_.inverse();
  ForEachVisibleTriangle(world_, [&](const Eigen::Vector3d& a_W, const Eigen::Vector3d& b_W, const Eigen::Vector3d& c_W, int geom) {
    const Eigen::Vector3d a = X_CW * a_W, b = X_CW * b_W, c = X_CW * c_W;
    if (a.z() < kNearPlane || b.z() < kNearPlane || c.z() < kNearPlane) return;
    zbuffer.Triangle(cam.Project(a), cam.Project(b), cam.Project(c), 1 / a.z(), 1 / b.z(), 1 / c.z(), value_of_geom(geom));
  });
  cv::Mat depth(cam.height, cam.width, CV_32FC1);
  for (int v = 0; v < cam.height; ++v) {
    const float* krow = zbuffer.keys().ptr<float>(v);
    float* drow = depth.ptr<float>(v);
    for (int u = 0; u < cam.width; ++u) drow[u] = krow[u] > 0 ? 1.0f / krow[u] : 0.0f;  // 0: nothing seen
  }
  frame.depth = depth;
  frame.intensity = zbuffer.values();  // shares the buffer, which outlives the z-buffer
  return frame;
}

perception::RgbdFrame SimCamera::CaptureObjectLabels() const {
  const mjModel* m = world_.model();
  return Render([&](int geom) {
    const int object = world_.ObjectOfBody(m->geom_bodyid[geom]);
    return uint8_t(object < 0 ? 0 : std::min(object + 1, 255));
  });
}

perception::RgbdFrame SimCamera::Capture() {
  const mjModel* m = world_.model();
  perception::RgbdFrame frame = Render([&](int geom) { return GrayOf(m->geom_rgba + 4 * geom); });
  perception::ApplySensorErrors(options_.sensor, frame, rng_);
  frame.sensor = options_.sensor;
  return frame;
}

}  // namespace form2fit::sim
