#include "form2fit/geometry/transform.h"

#include <cmath>

namespace form2fit::geometry {

RigidTransform Pose2::ToTransform(double z) const {
  RigidTransform X = RigidTransform::Identity();
  X.linear() = Eigen::AngleAxisd(yaw, Eigen::Vector3d::UnitZ()).toRotationMatrix();
  X.translation() = Eigen::Vector3d(x, y, z);
  return X;
}

Point2 Pose2::operator*(const Point2& p) const {
  const double c = std::cos(yaw), s = std::sin(yaw);
  return Point2(c * p.x() - s * p.y() + x, s * p.x() + c * p.y() + y);
}

Pose2 Pose2::operator*(const Pose2& b) const {
  Point2 t = (*this) * Point2(b.x, b.y);
  return Pose2{t.x(), t.y(), WrapAngle(yaw + b.yaw)};
}

Pose2 Pose2::Inverse() const {
  const double c = std::cos(yaw), s = std::sin(yaw);
  return Pose2{-(c * x + s * y), -(-s * x + c * y), WrapAngle(-yaw)};
}

double WrapAngle(double a) {
  a = std::fmod(a + M_PI, 2 * M_PI);
  if (a <= 0) a += 2 * M_PI;
  return a - M_PI;
}

double YawOf(const RigidTransform& X) {
  const Eigen::Matrix3d R = X.rotation();
  return std::atan2(R(1, 0), R(0, 0));
}

double YawErrorModuloSymmetry(double yaw_a, double yaw_b, int symmetry_order) {
  if (symmetry_order <= 0) return 0.0;
  const double period = 2 * M_PI / symmetry_order;
  double d = std::fmod(std::fabs(WrapAngle(yaw_a - yaw_b)), period);
  return std::min(d, period - d);
}

}  // namespace form2fit::geometry
