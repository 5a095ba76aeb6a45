#pragma once
/// Rigid transforms in monogram notation (X_WK: pose of kit frame K in world W).
///
/// SE(3) is Eigen::Isometry3d; planar poses (x, y, yaw about +z) are Pose2, used for kit and object
/// placements on the table. Units: metres and radians.

#include <Eigen/Geometry>

#include "form2fit/common/json.h"

namespace form2fit::geometry {

using RigidTransform = Eigen::Isometry3d;
using Point2 = Eigen::Vector2d;

/// Planar pose: translation (x, y) in metres and yaw in radians about +z.
struct Pose2 {
  double x = 0, y = 0, yaw = 0;

  /// The SE(3) transform of this planar pose lifted to height z (metres).
  RigidTransform ToTransform(double z = 0) const;
  /// Applies the pose to a planar point: R(yaw) p + t.
  Point2 operator*(const Point2& p) const;
  /// Composition: (a * b) maps b's frame through a.
  Pose2 operator*(const Pose2& b) const;
  Pose2 Inverse() const;
};

/// Wraps an angle to (-pi, pi].
double WrapAngle(double a);

/// Yaw (rotation about +z) of a transform's rotation, radians.
double YawOf(const RigidTransform& X);

/// Smallest |yaw difference| modulo 2*pi/symmetry_order; order 0 means fully symmetric (returns 0).
double YawErrorModuloSymmetry(double yaw_a, double yaw_b, int symmetry_order);

/// Of the turns that are `turn` modulo 2*pi/symmetry_order, the one nearest `near`, wrapped to
/// (-pi, pi]; order 0 (fully symmetric) returns `near` wrapped, order 1 `turn` wrapped.
double NearestEquivalentTurn(double turn, double near, int symmetry_order);

/// {"rotation": 3x3 rows, "translation": [x, y, z]} (camera.json's X_WC, docs/SENSORS.md).
Json ToJson(const RigidTransform& X);
/// Reads what ToJson writes; checks that the rotation is orthonormal with determinant +1.
/// @throws InputError naming the file and field.
RigidTransform RigidTransformFromJson(const JsonField& json);

}  // namespace form2fit::geometry
