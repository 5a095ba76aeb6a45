#include "form2fit/perception/pinhole_camera.h"

#include <chrono>
#include <cmath>
#include <filesystem>
#include <functional>
#include <limits>
#include <string>
#include <unistd.h>

#include <fmt/format.h>
#include <gtest/gtest.h>

#include "form2fit/perception/test/test_util.h"
#include <opencv2/imgcodecs.hpp>

#include "form2fit/common/error.h"
#include "form2fit/perception/image_io.h"

namespace form2fit::perception {
namespace {

namespace fs = std::filesystem;
using testing::Contains;
using testing::MessageOf;
using testing::TempDir;
using geometry::RigidTransform;

// Project/Unproject are a few double operations: round trips lose a few ulps of ~1e3 pixels.
constexpr double kPixelTol = 1e-9;
// The same, for points in metres.
constexpr double kPointTol = 1e-12;
// Depth PNGs store depth rounded to 0.1 mm counts: at most half a count lost, plus float32 rounding
// of depths up to 1.5 m (6e-8 m).
constexpr double kDepthFileTol = 0.00005 + 1e-7;

// A fresh directory under the system temp dir, removed at scope exit.
// Looks straight down from 1 m above W's origin: C's x along W's x, C's y along -y, optical axis -z.
RigidTransform DownLookingPose() {
  RigidTransform X_WC = RigidTransform::Identity();
  X_WC.linear() = Eigen::Vector3d(1, -1, -1).asDiagonal();
  X_WC.translation() = Eigen::Vector3d(0, 0, 1);
  return X_WC;
}

// A small frame (so file tests are quick) with a depth ramp, some dropout and an intensity ramp.
RgbdFrame MakeSmallFrame() {
  RgbdFrame frame;
  frame.camera = PinholeCamera{40, 30, 35.0, 36.0, 19.5, 14.25};
  frame.X_WC = DownLookingPose();
  frame.X_WC.translation() = Eigen::Vector3d(0.1, -0.2, 1.3);
  frame.intensity = cv::Mat(30, 40, CV_8UC1);
  frame.depth = cv::Mat(30, 40, CV_32FC1);
  for (int v = 0; v < 30; ++v)
    for (int u = 0; u < 40; ++u) {
      frame.intensity.at<uint8_t>(v, u) = static_cast<uint8_t>((7 * u + 3 * v) % 256);
      frame.depth.at<float>(v, u) = (u + v) % 11 == 0 ? 0.0f : 0.8f + 0.0123f * u + 0.0071f * v;
    }
  return frame;
}

// Passes if `text` contains `part`; prints both otherwise.
TEST(PinholeCamera, ProjectUnprojectRoundTrip) {
  const PinholeCamera camera{800, 620, 812.5, 790.25, 401.3, 305.7};
  for (double u : {0.0, 17.25, 399.5, 799.0})
    for (double v : {0.0, 309.5, 619.0})
      for (double z : {0.3, 1.0, 2.7}) {
        const Eigen::Vector3d p_C = camera.Unproject(u, v, z);
        EXPECT_DOUBLE_EQ(p_C.z(), z);
        const Eigen::Vector2d uv = camera.Project(p_C);
        EXPECT_NEAR(uv.x(), u, kPixelTol);
        EXPECT_NEAR(uv.y(), v, kPixelTol);
      }
  const Eigen::Vector3d p_C(-0.12, 0.05, 0.9);
  const Eigen::Vector2d uv = camera.Project(p_C);
  EXPECT_LT((camera.Unproject(uv.x(), uv.y(), p_C.z()) - p_C).norm(), kPointTol);
}

TEST(PinholeCamera, PrincipalPointUnprojectsOntoOpticalAxis) {
  const PinholeCamera camera;
  const Eigen::Vector3d p_C = camera.Unproject(camera.cx, camera.cy, 1.5);
  EXPECT_EQ(p_C, Eigen::Vector3d(0, 0, 1.5));
  // +x to the right of the image, +y down it.
  EXPECT_GT(camera.Unproject(camera.cx + 10, camera.cy, 1).x(), 0);
  EXPECT_GT(camera.Unproject(camera.cx, camera.cy + 10, 1).y(), 0);
}

TEST(PinholeCamera, ValidateReportsEveryBadField) {
  const PinholeCamera camera{0, 620, -3, std::numeric_limits<double>::quiet_NaN(), 1, 1};
  const std::string message = MessageOf([&] { camera.Validate("cam.json"); });
  EXPECT_TRUE(Contains(message, "cam.json: width: must be > 0, got 0"));
  EXPECT_TRUE(Contains(message, "cam.json: fx: must be > 0, got -3"));
  EXPECT_TRUE(Contains(message, "cam.json: fy: must be > 0, got nan"));
  EXPECT_NO_THROW(PinholeCamera{}.Validate("default"));
}

TEST(PinholeCamera, JsonRoundTripIsExact) {
  const PinholeCamera camera{640, 480, 600.123456789, 601.5, 319.25, 241.125};
  const Json json = ToJson(camera);
  // Through text, as files do.
  const Json reparsed = Json::parse(json.dump(2));
  const PinholeCamera back = PinholeCameraFromJson(JsonField(reparsed, "camera.json", ""));
  EXPECT_EQ(back.width, 640);
  EXPECT_EQ(back.height, 480);
  EXPECT_EQ(back.fx, camera.fx);
  EXPECT_EQ(back.fy, camera.fy);
  EXPECT_EQ(back.cx, camera.cx);
  EXPECT_EQ(back.cy, camera.cy);
}

TEST(PinholeCamera, JsonBadFieldNamesFileAndField) {
  Json json = ToJson(PinholeCamera{});
  json["fx"] = -3;
  EXPECT_EQ(MessageOf([&] { PinholeCameraFromJson(JsonField(json, "DIR/camera.json", "")); }),
            "DIR/camera.json: fx: must be > 0, got -3");
  json = ToJson(PinholeCamera{});
  json.erase("cy");
  EXPECT_EQ(MessageOf([&] { PinholeCameraFromJson(JsonField(json, "DIR/camera.json", "")); }),
            "DIR/camera.json: cy: missing");
  json = ToJson(PinholeCamera{});
  json["width"] = 800.5;
  EXPECT_TRUE(Contains(MessageOf([&] { PinholeCameraFromJson(JsonField(json, "DIR/camera.json", "")); }),
                       "DIR/camera.json: width: must be an integer"));
}

TEST(RgbdFrame, ValidateRejectsNaNDepthNamingTheField) {
  RgbdFrame frame = MakeSmallFrame();
  frame.depth.at<float>(5, 7) = std::numeric_limits<float>::quiet_NaN();
  EXPECT_TRUE(Contains(MessageOf([&] { frame.Validate("frame"); }),
                       "frame: depth: 1 pixel(s) are NaN, infinite or negative (first at u=7, v=5: nan)"));
}

TEST(RgbdFrame, ValidateRejectsImagesNotMatchingIntrinsics) {
  RgbdFrame frame = MakeSmallFrame();
  frame.intensity = cv::Mat(31, 40, CV_8UC1, cv::Scalar(0));
  frame.depth = cv::Mat(30, 40, CV_16UC1, cv::Scalar(0));
  const std::string message = MessageOf([&] { frame.Validate("frame"); });
  EXPECT_TRUE(Contains(message, "frame: intensity: size 40x31 does not match camera width/height 40x30"));
  EXPECT_TRUE(Contains(message, "frame: depth: must be a non-empty 32-bit float single-channel image"));
}

TEST(RgbdFrame, WriteReadRoundTrip) {
  TempDir tmp("pinhole_camera_test");
  const fs::path dir = tmp.path() / "frame";
  const RgbdFrame frame = MakeSmallFrame();
  WriteRgbdFrame(dir, frame);
  EXPECT_TRUE(fs::exists(dir / "intensity.png"));
  EXPECT_TRUE(fs::exists(dir / "depth.png"));
  EXPECT_TRUE(fs::exists(dir / "camera.json"));

  const RgbdFrame back = ReadRgbdFrame(dir);
  EXPECT_EQ(back.camera.width, frame.camera.width);
  EXPECT_EQ(back.camera.height, frame.camera.height);
  EXPECT_EQ(back.camera.fx, frame.camera.fx);
  EXPECT_EQ(back.camera.fy, frame.camera.fy);
  EXPECT_EQ(back.camera.cx, frame.camera.cx);
  EXPECT_EQ(back.camera.cy, frame.camera.cy);
  EXPECT_EQ(back.X_WC.matrix(), frame.X_WC.matrix());
  ASSERT_EQ(back.intensity.type(), CV_8UC1);
  ASSERT_EQ(back.depth.type(), CV_32FC1);
  EXPECT_EQ(cv::countNonZero(back.intensity != frame.intensity), 0);
  for (int v = 0; v < frame.depth.rows; ++v)
    for (int u = 0; u < frame.depth.cols; ++u) {
      const float d = frame.depth.at<float>(v, u), d_back = back.depth.at<float>(v, u);
      if (d == 0)
        EXPECT_EQ(d_back, 0.0f) << "dropout must stay dropout at u=" << u << " v=" << v;
      else
        EXPECT_NEAR(d_back, d, kDepthFileTol) << "u=" << u << " v=" << v;
    }
  // Depth is stored as rounded tenths of a millimetre, and camera.json says so.
  const cv::Mat depth_counts = cv::imread((dir / "depth.png").string(), cv::IMREAD_UNCHANGED);
  ASSERT_EQ(depth_counts.type(), CV_16UC1);
  EXPECT_EQ(depth_counts.at<uint16_t>(0, 1),
            static_cast<uint16_t>(std::lround(frame.depth.at<float>(0, 1) * 10000)));
  EXPECT_EQ(ReadJsonFile(dir / "camera.json").at("depth_unit_m").get<double>(), 0.0001);
}

TEST(RgbdFrame, RoundTripKeepsATenthOfAMillimetre) {
  TempDir tmp("pinhole_camera_test");
  RgbdFrame frame = MakeSmallFrame();
  frame.depth.at<float>(4, 6) = 0.98766f;  // 987.66 mm: 9877 counts, 987.7 mm
  WriteRgbdFrame(tmp.path(), frame);
  const RgbdFrame back = ReadRgbdFrame(tmp.path());
  EXPECT_NEAR(back.depth.at<float>(4, 6), 0.98766, kDepthFileTol);
  EXPECT_GT(std::abs(back.depth.at<float>(4, 6) - 0.988), 0.0002) << "not rounded to whole millimetres";
}

TEST(RgbdFrame, WriteRejectsDepthBeyondTheUint16Range) {
  TempDir tmp("pinhole_camera_test");
  RgbdFrame frame = MakeSmallFrame();
  frame.depth.at<float>(2, 3) = 7.0f;
  EXPECT_EQ(MessageOf([&] { WriteRgbdFrame(tmp.path() / "f", frame); }),
            (tmp.path() / "f" / "depth.png").string() +
                ": depth at u=3, v=2 is 7 m; a uint16 PNG in 0.1 mm units holds 0 to 6.5535 m");
}

// A RealSense logger writes whole millimetres and says so in camera.json.
TEST(RgbdFrame, ReadHonoursTheDepthUnitCameraJsonDeclares) {
  TempDir tmp("pinhole_camera_test");
  WriteRgbdFrame(tmp.path(), MakeSmallFrame());
  ASSERT_TRUE(cv::imwrite((tmp.path() / "depth.png").string(), cv::Mat(30, 40, CV_16UC1, cv::Scalar(1234))));
  const fs::path camera_path = tmp.path() / "camera.json";
  Json json = ReadJsonFile(camera_path);
  json["depth_unit_m"] = 0.001;
  WriteJsonFile(camera_path, json);
  EXPECT_NEAR(ReadRgbdFrame(tmp.path()).depth.at<float>(7, 9), 1.234, kDepthFileTol);
}

// Frames written before the unit was recorded (and loggers that do not record it) are millimetres.
TEST(RgbdFrame, ReadWithoutADepthUnitReadsMillimetres) {
  TempDir tmp("pinhole_camera_test");
  WriteRgbdFrame(tmp.path(), MakeSmallFrame());
  ASSERT_TRUE(cv::imwrite((tmp.path() / "depth.png").string(), cv::Mat(30, 40, CV_16UC1, cv::Scalar(1234))));
  const fs::path camera_path = tmp.path() / "camera.json";
  Json json = ReadJsonFile(camera_path);
  json.erase("depth_unit_m");
  WriteJsonFile(camera_path, json);
  EXPECT_NEAR(ReadRgbdFrame(tmp.path()).depth.at<float>(7, 9), 1.234, kDepthFileTol);
}

TEST(RgbdFrame, ReadRejectsABadDepthUnitNamingFileAndField) {
  TempDir tmp("pinhole_camera_test");
  WriteRgbdFrame(tmp.path(), MakeSmallFrame());
  const fs::path camera_path = tmp.path() / "camera.json";
  Json json = ReadJsonFile(camera_path);
  for (const Json& bad : {Json(-0.001), Json(0), Json("mm")}) {
    json["depth_unit_m"] = bad;
    WriteJsonFile(camera_path, json);
    EXPECT_EQ(MessageOf([&] { ReadRgbdFrame(tmp.path()); }),
              camera_path.string() + ": depth_unit_m: must be a finite number of metres per count > 0 (0.001 for millimetres), got " +
                  bad.dump());
  }
}

TEST(RgbdFrame, ReadMissingDepthNamesThePath) {
  TempDir tmp("pinhole_camera_test");
  WriteRgbdFrame(tmp.path(), MakeSmallFrame());
  fs::remove(tmp.path() / "depth.png");
  EXPECT_EQ(MessageOf([&] { ReadRgbdFrame(tmp.path()); }),
            (tmp.path() / "depth.png").string() + ": cannot open file");
}

TEST(RgbdFrame, ReadWrongDepthSizeNamesFileAndSizes) {
  TempDir tmp("pinhole_camera_test");
  RgbdFrame frame;  // default 800x620 camera
  frame.intensity = cv::Mat(620, 800, CV_8UC1, cv::Scalar(9));
  frame.depth = cv::Mat(620, 800, CV_32FC1, cv::Scalar(1.0f));
  WriteRgbdFrame(tmp.path(), frame);
  ASSERT_TRUE(
      cv::imwrite((tmp.path() / "depth.png").string(), cv::Mat(480, 640, CV_16UC1, cv::Scalar(1000))));
  EXPECT_EQ(
      MessageOf([&] { ReadRgbdFrame(tmp.path()); }),
      (tmp.path() / "depth.png").string() + ": size 640x480 does not match camera.json width/height 800x620");
}

TEST(RgbdFrame, ReadEightBitDepthIsRejected) {
  TempDir tmp("pinhole_camera_test");
  WriteRgbdFrame(tmp.path(), MakeSmallFrame());
  ASSERT_TRUE(cv::imwrite((tmp.path() / "depth.png").string(), cv::Mat(30, 40, CV_8UC1, cv::Scalar(1))));
  EXPECT_TRUE(Contains(MessageOf([&] { ReadRgbdFrame(tmp.path()); }),
                       (tmp.path() / "depth.png").string() + ": expected 16-bit single channel PNG"));
}

TEST(RgbdFrame, ReadBadCameraFieldNamesFileAndField) {
  TempDir tmp("pinhole_camera_test");
  WriteRgbdFrame(tmp.path(), MakeSmallFrame());
  const fs::path camera_path = tmp.path() / "camera.json";
  Json json = ReadJsonFile(camera_path);
  json["fx"] = -3;
  WriteJsonFile(camera_path, json);
  EXPECT_EQ(MessageOf([&] { ReadRgbdFrame(tmp.path()); }),
            camera_path.string() + ": fx: must be > 0, got -3");

  json["fx"] = 35.0;
  json["X_WC"]["rotation"][2][2] = 0.5;
  WriteJsonFile(camera_path, json);
  EXPECT_TRUE(Contains(MessageOf([&] { ReadRgbdFrame(tmp.path()); }),
                       camera_path.string() + ": X_WC.rotation: must be orthonormal"));
}

TEST(RgbdFrame, ReadConvertsColourIntensityToGray) {
  TempDir tmp("pinhole_camera_test");
  const RgbdFrame frame = MakeSmallFrame();
  WriteRgbdFrame(tmp.path(), frame);
  ASSERT_TRUE(
      cv::imwrite((tmp.path() / "intensity.png").string(), cv::Mat(30, 40, CV_8UC3, cv::Scalar(80, 80, 80))));
  const RgbdFrame back = ReadRgbdFrame(tmp.path());
  ASSERT_EQ(back.intensity.type(), CV_8UC1);
  EXPECT_EQ(back.intensity.at<uint8_t>(3, 4), 80);
}

}  // namespace
}  // namespace form2fit::perception
