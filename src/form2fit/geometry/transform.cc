#include "form2fit/geometry/transform.h"

#include <cmath>

#include <fmt/format.h>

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

double NearestEquivalentTurn(double turn, double near, int symmetry_order) {
  if (symmetry_order <= 0) return WrapAngle(near);
  const double period = 2 * M_PI / symmetry_order;
  return WrapAngle(near + std::remainder(turn - near, period));
}

namespace {
constexpr double kOrthonormalTol = 1e-6;  // rotation entries from JSON carry ~1e-16 error.
}  // namespace

Json ToJson(const RigidTransform& X) {
  const Eigen::Matrix3d R = X.linear();
  const Eigen::Vector3d t = X.translation();
  Json rotation = Json::array();
  for (int i = 0; i < 3; ++i) rotation.push_back(Json{R(i, 0), R(i, 1), R(i, 2)});
  return Json{{"rotation", rotation}, {"translation", Json{t.x(), t.y(), t.z()}}};
}

RigidTransform RigidTransformFromJson(const JsonField& json) {
  json.ExpectObject();
  const JsonField rotation = json.At("rotation");
  rotation.ExpectArray();
  if (rotation.size() != 3) rotation.Fail(fmt::format("must have 3 rows, got {}", rotation.size()));
  Eigen::Matrix3d R;
  for (size_t i = 0; i < 3; ++i) {
    const JsonField row = rotation.At(i);
    row.ExpectArray();
    if (row.size() != 3) row.Fail(fmt::format("must have 3 entries, got {}", row.size()));
    for (size_t j = 0; j < 3; ++j) R(i, j) = row.At(j).Number();
  }
  const double orthonormal_error = (R.transpose() * R - Eigen::Matrix3d::Identity()).cwiseAbs().maxCoeff();
  if (orthonormal_error > kOrthonormalTol)
    rotation.Fail(fmt::format("must be orthonormal within {}, max |R^T R - I| is {:.3g}", kOrthonormalTol,
                              orthonormal_error));
  const double det = R.determinant();
  if (std::abs(det - 1.0) > kOrthonormalTol)
    rotation.Fail(fmt::format("must have determinant +1 (a rotation, not a reflection), got {:.6g}", det));

  const JsonField translation = json.At("translation");
  translation.ExpectArray();
  if (translation.size() != 3)
    translation.Fail(fmt::format("must have 3 entries, got {}", translation.size()));
  RigidTransform X = RigidTransform::Identity();
  X.linear() = R;
  for (size_t i = 0; i < 3; ++i) X.translation()[i] = translation.At(i).Number();
  return X;
}

}  // namespace form2fit::geometry
