#pragma once
/// Pinhole camera intrinsics and the RGB-D frame a camera delivers (simulated or real).
///
/// Camera frame C: +z along the optical axis, +x to the right of the image, +y down the image.
/// Pixel (u, v) = (column, row); the centre of pixel (0, 0) is at (0, 0).

#include <filesystem>
#include <optional>

#include <Eigen/Core>
#include <opencv2/core.hpp>

#include "form2fit/common/json.h"
#include "form2fit/geometry/transform.h"
#include "form2fit/perception/sensor_profile.h"

namespace form2fit::perception {

struct PinholeCamera {
  int width = 800;    ///< pixels
  int height = 620;   ///< pixels
  double fx = 800.0;  ///< focal length, pixels
  double fy = 800.0;
  double cx = 399.5;  ///< principal point, pixels
  double cy = 309.5;

  /// @throws InputError naming `context` if sizes or focal lengths are not positive and finite.
  void Validate(const std::string& context) const;
  /// Pixel of a point in C (z > 0).
  Eigen::Vector2d Project(const Eigen::Vector3d& p_C) const;
  /// Point in C at pixel (u, v) with depth z (metres along +z).
  Eigen::Vector3d Unproject(double u, double v, double z) const;
};

/// One RGB-D capture. Depth is metres along the optical axis; 0 marks an invalid pixel (dropout).
struct RgbdFrame {
  cv::Mat intensity;  ///< (height x width) CV_8UC1, 0..255.
  cv::Mat depth;      ///< (height x width) CV_32FC1, metres; 0 = no reading.
  PinholeCamera camera;
  /// The camera pose in W that the software believes (its extrinsic calibration); a simulated
  /// sensor with a calibration error renders from a slightly different true pose.
  geometry::RigidTransform X_WC = geometry::RigidTransform::Identity();
  /// The error model the frame was made with (simulated), or what a logger declared in
  /// camera.json's "sensor"; none for an undeclared real sensor.
  std::optional<SensorProfile> sensor;

  /// @throws InputError naming `context` if image sizes or types disagree with the intrinsics,
  /// or depth holds NaN, infinite or negative values.
  void Validate(const std::string& context) const;
};

Json ToJson(const PinholeCamera& camera);
/// @throws InputError "CONTEXT: FIELD: ..." on missing or bad fields.
PinholeCamera PinholeCameraFromJson(const JsonField& json);

/// Writes DIR/intensity.png (8-bit), DIR/depth.png (uint16 counts of kDepthUnit, 0.1 mm; 0 =
/// invalid) and DIR/camera.json (intrinsics, X_WC, "depth_unit_m": 0.0001 and the sensor profile
/// when known), the layout a real sensor logger can produce too.
/// @throws InputError naming the file and pixel on a depth beyond 6.5535 m, or a frame that fails
/// RgbdFrame::Validate.
void WriteRgbdFrame(const std::filesystem::path& dir, const RgbdFrame& frame);
/// Reads the layout WriteRgbdFrame writes, depth in the unit camera.json declares under
/// "depth_unit_m" (metres per count; a logger writing millimetres declares 0.001); without the key,
/// whole millimetres, as form2fit wrote before. @throws InputError naming the file and field.
RgbdFrame ReadRgbdFrame(const std::filesystem::path& dir);

}  // namespace form2fit::perception
