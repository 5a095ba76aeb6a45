#include "form2fit/perception/pinhole_camera.h"

#include <cmath>
#include <cstdint>
#include <fstream>
#include <iterator>
#include <vector>

#include <fmt/format.h>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "form2fit/common/error.h"
#include "form2fit/perception/image_io.h"

namespace form2fit::perception {
namespace {


}  // namespace

// ---------------------------------------------------------------------------------------------
// PinholeCamera

void PinholeCamera::Validate(const std::string& context) const {
  ProblemList problems(context);
  if (width <= 0) problems.Add("width", fmt::format("must be > 0, got {}", width));
  if (height <= 0) problems.Add("height", fmt::format("must be > 0, got {}", height));
  if (!(std::isfinite(fx) && fx > 0)) problems.Add("fx", fmt::format("must be > 0, got {}", fx));
  if (!(std::isfinite(fy) && fy > 0)) problems.Add("fy", fmt::format("must be > 0, got {}", fy));
  if (!std::isfinite(cx)) problems.Add("cx", fmt::format("must be finite, got {}", cx));
  if (!std::isfinite(cy)) problems.Add("cy", fmt::format("must be finite, got {}", cy));
  problems.ThrowIfAny();
}

Eigen::Vector2d PinholeCamera::Project(const Eigen::Vector3d& p_C) const {
  return Eigen::Vector2d(fx * p_C.x() / p_C.z() + cx, fy * p_C.y() / p_C.z() + cy);
}

Eigen::Vector3d PinholeCamera::Unproject(double u, double v, double z) const {
  return Eigen::Vector3d((u - cx) / fx * z, (v - cy) / fy * z, z);
}

// ---------------------------------------------------------------------------------------------
// RgbdFrame

void RgbdFrame::Validate(const std::string& context) const {
  camera.Validate(context + ": camera");
  ProblemList problems(context);
  const std::string expected_size = fmt::format("{}x{}", camera.width, camera.height);
  if (intensity.type() != CV_8UC1 || intensity.empty())
    problems.Add("intensity", fmt::format("must be a non-empty 8-bit single-channel image, got {} {}x{}",
                                          DescribeType(intensity.type()), intensity.cols, intensity.rows));
  else if (intensity.cols != camera.width || intensity.rows != camera.height)
    problems.Add("intensity", fmt::format("size {}x{} does not match camera width/height {}", intensity.cols,
                                          intensity.rows, expected_size));
  bool depth_ok = true;
  if (depth.type() != CV_32FC1 || depth.empty()) {
    problems.Add("depth", fmt::format("must be a non-empty 32-bit float single-channel image, got {} {}x{}",
                                      DescribeType(depth.type()), depth.cols, depth.rows));
    depth_ok = false;
  } else if (depth.cols != camera.width || depth.rows != camera.height) {
    problems.Add("depth", fmt::format("size {}x{} does not match camera width/height {}", depth.cols,
                                      depth.rows, expected_size));
  }
  if (depth_ok) {
    // One pass; report how many pixels are bad and where the first one is.
    long bad = 0;
    int first_u = -1, first_v = -1;
    float first_value = 0;
    for (int v = 0; v < depth.rows; ++v) {
      const float* row = depth.ptr<float>(v);
      for (int u = 0; u < depth.cols; ++u) {
        const float d = row[u];
        if (std::isfinite(d) && d >= 0) continue;
        if (bad++ == 0) first_u = u, first_v = v, first_value = d;
      }
    }
    if (bad > 0)
      problems.Add("depth", fmt::format("{} pixel(s) are NaN, infinite or negative (first at u={}, v={}: {})",
                                        bad, first_u, first_v, first_value));
  }
  if (!X_WC.matrix().allFinite()) problems.Add("X_WC", "must be finite");
  problems.ThrowIfAny();
}

// ---------------------------------------------------------------------------------------------
// JSON

Json ToJson(const PinholeCamera& camera) {
  return Json{{"width", camera.width}, {"height", camera.height}, {"fx", camera.fx},
              {"fy", camera.fy},       {"cx", camera.cx},         {"cy", camera.cy}};
}

PinholeCamera PinholeCameraFromJson(const JsonField& json) {
  json.ExpectObject();
  PinholeCamera camera;
  camera.width = json.At("width").Integer();
  camera.height = json.At("height").Integer();
  camera.fx = json.At("fx").Number();
  camera.fy = json.At("fy").Number();
  camera.cx = json.At("cx").Number();
  camera.cy = json.At("cy").Number();
  camera.Validate(json.Where());
  return camera;
}

// ---------------------------------------------------------------------------------------------
// Files

void WriteRgbdFrame(const std::filesystem::path& dir, const RgbdFrame& frame) {
  frame.Validate(dir.string());
  const std::filesystem::path depth_path = dir / "depth.png";
  // Readings below half a count (0.05 mm) round to 0 and so become invalid; no sensor reads that close.
  const cv::Mat depth_counts = MetresToPngCounts(frame.depth, kDepthUnit, depth_path, "depth", true);
  std::error_code ec;
  std::filesystem::create_directories(dir, ec);
  if (ec) throw InputError(fmt::format("{}: cannot create directory: {}", dir.string(), ec.message()));
  WritePngFile(dir / "intensity.png", frame.intensity);
  WritePngFile(depth_path, depth_counts);
  // camera.json last: its presence marks a complete frame.
  Json json = ToJson(frame.camera);
  json["X_WC"] = geometry::ToJson(frame.X_WC);
  json[kDepthUnitKey] = kDepthUnit;
  if (frame.sensor) json["sensor"] = ToJson(*frame.sensor);
  WriteJsonFile(dir / "camera.json", json);
}

RgbdFrame ReadRgbdFrame(const std::filesystem::path& dir) {
  const std::filesystem::path camera_path = dir / "camera.json";
  const std::filesystem::path intensity_path = dir / "intensity.png";
  const std::filesystem::path depth_path = dir / "depth.png";

  RgbdFrame frame;
  const Json json = ReadJsonFile(camera_path);
  const JsonField root(json, camera_path.string(), "");
  frame.camera = PinholeCameraFromJson(root);
  frame.X_WC = geometry::RigidTransformFromJson(root.At("X_WC"));
  if (root.Has("sensor")) frame.sensor = SensorProfileFromJson(root.At("sensor"));
  const double depth_unit = DepthUnitFromJson(root);
  const int width = frame.camera.width, height = frame.camera.height;

  cv::Mat intensity = ReadPngFile(intensity_path);
  // A logger may store colour; the heightmap uses one intensity channel.
  if (intensity.type() == CV_8UC3) {
    cv::cvtColor(intensity, frame.intensity, cv::COLOR_BGR2GRAY);
  } else if (intensity.type() == CV_8UC4) {
    cv::cvtColor(intensity, frame.intensity, cv::COLOR_BGRA2GRAY);
  } else if (intensity.type() == CV_8UC1) {
    frame.intensity = intensity;
  } else {
    throw InputError(fmt::format("{}: expected 8-bit gray or colour PNG, got {}", intensity_path.string(),
                                 DescribeType(intensity.type())));
  }
  if (frame.intensity.cols != width || frame.intensity.rows != height)
    throw InputError(fmt::format("{}: size {}x{} does not match camera.json width/height {}x{}",
                                 intensity_path.string(), frame.intensity.cols, frame.intensity.rows, width,
                                 height));

  const cv::Mat depth_counts = ReadPngFile(depth_path);
  if (depth_counts.type() != CV_16UC1)
    throw InputError(fmt::format("{}: expected 16-bit single channel PNG, got {}", depth_path.string(),
                                 DescribeType(depth_counts.type())));
  if (depth_counts.cols != width || depth_counts.rows != height)
    throw InputError(fmt::format("{}: size {}x{} does not match camera.json width/height {}x{}",
                                 depth_path.string(), depth_counts.cols, depth_counts.rows, width, height));
  frame.depth = PngCountsToMetres(depth_counts, depth_unit);
  return frame;
}

}  // namespace form2fit::perception
