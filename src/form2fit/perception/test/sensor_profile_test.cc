#include "form2fit/perception/sensor_profile.h"

#include <cmath>

#include <gtest/gtest.h>

#include "form2fit/common/error.h"
#include "form2fit/perception/pinhole_camera.h"
#include "form2fit/perception/test/test_util.h"

namespace form2fit::perception {
namespace {

using testing::Contains;
using testing::MessageOf;

constexpr double kCameraHeight = 1.0;   // metres above the table
constexpr double kBlockHalf = 0.03;     // a 60 mm square block at the image centre ...
constexpr double kBlockHeight = 0.03;   // ... 30 mm tall
// The measured noise must match the documented standard deviation within this fraction.
constexpr double kNoiseTolerance = 0.2;

// The cell's camera straight down over a flat table, optionally with a raised block under the
// optical axis; the camera sees no side walls of the block from straight above its centre.
RgbdFrame SyntheticFrame(bool block) {
  RgbdFrame f;
  f.camera = PinholeCamera{880, 700, 800.0, 800.0, 439.5, 349.5};
  f.depth = cv::Mat(f.camera.height, f.camera.width, CV_32FC1, cv::Scalar(kCameraHeight));
  f.intensity = cv::Mat(f.camera.height, f.camera.width, CV_8UC1, cv::Scalar(100));
  if (block) {
    const double top = kCameraHeight - kBlockHeight;
    for (int v = 0; v < f.camera.height; ++v)
      for (int u = 0; u < f.camera.width; ++u) {
        const Eigen::Vector3d p = f.camera.Unproject(u, v, top);
        if (std::fabs(p.x()) <= kBlockHalf && std::fabs(p.y()) <= kBlockHalf) f.depth.at<float>(v, u) = float(top);
      }
  }
  return f;
}

// Pixel column where the block's edge at camera x = x_edge is seen, at the block's top.
int ColumnOf(const PinholeCamera& cam, double x) { return int(std::lround(cam.cx + cam.fx * x / (kCameraHeight - kBlockHeight))); }

TEST(SensorProfile, StructuredLightNoiseHasTheDocumentedDeviationAndIdealHasNone) {
  for (const std::string name : {"ideal", "structured-light", "stereo"}) {
    SensorProfile p = NamedSensorProfile(name);
    p.dropout = 0;  // measure the noise alone
    RgbdFrame f = SyntheticFrame(false);
    Rng rng = MakeRng(3);
    ApplySensorErrors(p, f, rng);
    double sum = 0, sum2 = 0;
    long n = 0;
    for (int v = 0; v < f.depth.rows; ++v)
      for (int u = 0; u < f.depth.cols; ++u) {
        const double e = f.depth.at<float>(v, u) - kCameraHeight;
        sum += e, sum2 += e * e, ++n;
      }
    const double stddev = std::sqrt(sum2 / n - (sum / n) * (sum / n));
    if (name == "ideal") {
      EXPECT_EQ(stddev, 0.0);
    } else {
      EXPECT_NEAR(stddev, p.depth_noise, kNoiseTolerance * p.depth_noise) << name;
      EXPECT_NEAR(sum / n, 0.0, 0.05 * p.depth_noise) << name << ": the noise is unbiased";
    }
  }
  EXPECT_GE(NamedSensorProfile("structured-light").depth_noise, 0.3e-3) << "the issue's floor at the kit";
}

// Dropout, depth noise and intensity noise are drawn per pixel from separate streams of one
// counter-based generator: each has its stated size, and they are independent of each other and
// of the neighbouring pixel.
TEST(SensorProfile, DropoutAndIntensityNoiseHaveTheirStatedSizesAndTheStreamsAreIndependent) {
  SensorProfile p = NamedSensorProfile("stereo");
  p.baseline = 0;  // no shadows: every pixel of the flat table is a candidate for dropout
  RgbdFrame f = SyntheticFrame(false);
  Rng rng = MakeRng(12);
  ApplySensorErrors(p, f, rng);
  long n = 0, dropped = 0;
  double sum_d = 0, sum_i = 0, sum_dd = 0, sum_ii = 0, sum_di = 0, sum_dr = 0, sum_dropped_noise = 0;
  for (int v = 0; v < f.depth.rows; ++v)
    for (int u = 0; u + 1 < f.depth.cols; ++u) {
      ++n;
      const double i = f.intensity.at<uint8_t>(v, u) - 100.0;
      sum_i += i, sum_ii += i * i;
      if (f.depth.at<float>(v, u) == 0) {
        ++dropped;
        sum_dropped_noise += i;
        continue;
      }
      const double d = (f.depth.at<float>(v, u) - kCameraHeight) / p.depth_noise;
      const float right = f.depth.at<float>(v, u + 1);
      const double dr = right > 0 ? (right - kCameraHeight) / p.depth_noise : 0;
      sum_d += d, sum_dd += d * d, sum_di += d * i, sum_dr += d * dr;
    }
  const double rate = double(dropped) / n;
  EXPECT_NEAR(rate, p.dropout, 0.1 * p.dropout) << "dropout at its stated probability";
  const double i_sd = std::sqrt(sum_ii / n - (sum_i / n) * (sum_i / n));
  // Rounding to whole grey levels adds 1/12 to the variance.
  EXPECT_NEAR(i_sd, std::sqrt(p.intensity_noise * p.intensity_noise + 1.0 / 12), kNoiseTolerance * p.intensity_noise);
  EXPECT_NEAR(sum_i / n, 0.0, 0.05 * p.intensity_noise) << "unbiased";
  const long kept = n - dropped;
  const double d_sd = std::sqrt(sum_dd / kept - (sum_d / kept) * (sum_d / kept));
  const double i_kept_sd = i_sd;
  // Correlations: a shared stream or a hash that leaks between neighbours would show here.
  EXPECT_NEAR(sum_di / kept / (d_sd * i_kept_sd), 0.0, 0.01) << "depth noise vs intensity noise";
  EXPECT_NEAR(sum_dr / kept / (d_sd * d_sd), 0.0, 0.01) << "depth noise of neighbouring pixels";
  EXPECT_NEAR(sum_dropped_noise / dropped, 0.0, 0.1 * p.intensity_noise) << "dropout vs intensity noise";
}

TEST(SensorProfile, NoiseGrowsWithTheSquareOfDepth) {
  SensorProfile p = NamedSensorProfile("structured-light");
  p.dropout = 0;
  RgbdFrame f = SyntheticFrame(false);
  f.depth.setTo(2 * kCameraHeight);
  Rng rng = MakeRng(4);
  ApplySensorErrors(p, f, rng);
  cv::Scalar mean, stddev;
  cv::meanStdDev(f.depth, mean, stddev);
  EXPECT_NEAR(stddev[0], 4 * p.depth_noise, kNoiseTolerance * 4 * p.depth_noise);
}

TEST(SensorProfile, ARaisedBlockCastsMissingPixelsOnItsShadowSideOnly) {
  SensorProfile p;  // shadows alone
  p.baseline = 0.3;  // the projector sits along +x of the camera: shadows fall towards -x
  RgbdFrame f = SyntheticFrame(true);
  Rng rng = MakeRng(5);
  ApplySensorErrors(p, f, rng);
  const int row = int(f.camera.cy);
  const int left = ColumnOf(f.camera, -kBlockHalf), right = ColumnOf(f.camera, kBlockHalf);
  // The shadow's width on the table: fx * b * (1/z_top - 1/z_table) pixels.
  const double width = f.camera.fx * p.baseline * (1 / (kCameraHeight - kBlockHeight) - 1 / kCameraHeight);
  int missing_left = 0, missing_right = 0, missing_elsewhere = 0;
  for (int u = 0; u < f.depth.cols; ++u) {
    if (f.depth.at<float>(row, u) != 0) continue;
    if (u < left && u >= left - width - 2) ++missing_left;
    else if (u > right && u <= right + width + 2) ++missing_right;
    else ++missing_elsewhere;
  }
  EXPECT_NEAR(missing_left, width, 2.0) << "shadow on the -x side";
  EXPECT_EQ(missing_right, 0);
  EXPECT_EQ(missing_elsewhere, 0);
  p.baseline = -0.3;  // projector on the other side: the shadow moves to +x
  RgbdFrame g = SyntheticFrame(true);
  ApplySensorErrors(p, g, rng);
  EXPECT_EQ(g.depth.at<float>(row, left - 2), float(kCameraHeight));
  EXPECT_EQ(g.depth.at<float>(row, right + 2), 0.0f);
}

TEST(SensorProfile, FlyingPixelsAppearOnlyAtDepthSteps) {
  SensorProfile p;
  p.flying_pixels = 1.0;  // every step pixel flies; nothing else changes
  const RgbdFrame ideal = SyntheticFrame(true);
  RgbdFrame f = SyntheticFrame(true);
  Rng rng = MakeRng(6);
  ApplySensorErrors(p, f, rng);
  int changed = 0, changed_off_step = 0;
  for (int v = 1; v + 1 < f.depth.rows; ++v)
    for (int u = 1; u + 1 < f.depth.cols; ++u) {
      const float z = ideal.depth.at<float>(v, u);
      if (f.depth.at<float>(v, u) == z) continue;
      ++changed;
      const bool step = std::fabs(ideal.depth.at<float>(v, u - 1) - z) > p.edge_step || std::fabs(ideal.depth.at<float>(v, u + 1) - z) > p.edge_step ||
                        std::fabs(ideal.depth.at<float>(v - 1, u) - z) > p.edge_step || std::fabs(ideal.depth.at<float>(v + 1, u) - z) > p.edge_step;
      changed_off_step += !step;
      const float d = f.depth.at<float>(v, u);
      EXPECT_TRUE(d >= kCameraHeight - kBlockHeight - 1e-6 && d <= kCameraHeight + 1e-6) << "between the two sides";
    }
  EXPECT_GT(changed, 100) << "the block's outline (about 4 x 49 pixels on each side)";
  EXPECT_EQ(changed_off_step, 0);
}

TEST(SensorProfile, SteepSurfacesReturnNothing) {
  SensorProfile p;
  p.max_incidence = 60 * M_PI / 180;
  // A ramp over columns [390, 490) under the optical axis, rising `rise` metres per pixel
  // (pixels are 1.25 mm on the table), flat table elsewhere.
  auto ramp = [](double rise) {
    RgbdFrame f = SyntheticFrame(false);
    for (int v = 0; v < f.depth.rows; ++v)
      for (int u = 390; u < 490; ++u) f.depth.at<float>(v, u) = float(kCameraHeight - rise * (490 - u));
    return f;
  };
  RgbdFrame gentle = ramp(0.00075), steep = ramp(0.003);  // atan(0.75 / 1.25) = 31 deg, atan(3 / 1.25) = 67 deg
  Rng rng = MakeRng(7);
  ApplySensorErrors(p, gentle, rng);
  ApplySensorErrors(p, steep, rng);
  const int row = gentle.depth.rows / 2;
  EXPECT_GT(gentle.depth.at<float>(row, 440), 0.0f) << "a 31-degree slope is seen";
  EXPECT_EQ(steep.depth.at<float>(row, 440), 0.0f) << "a 67-degree slope is not";
  EXPECT_GT(steep.depth.at<float>(row, 700), 0.0f) << "the flat table is";
}

TEST(SensorProfile, TheSameSeedGivesTheSameFrame) {
  const SensorProfile p = NamedSensorProfile("structured-light");
  RgbdFrame a = SyntheticFrame(true), b = SyntheticFrame(true), c = SyntheticFrame(true);
  Rng ra = MakeRng(9), rb = MakeRng(9), rc = MakeRng(10);
  ApplySensorErrors(p, a, ra);
  ApplySensorErrors(p, b, rb);
  ApplySensorErrors(p, c, rc);
  EXPECT_EQ(cv::norm(a.depth, b.depth, cv::NORM_INF), 0.0);
  EXPECT_EQ(cv::norm(a.intensity, b.intensity, cv::NORM_INF), 0.0);
  EXPECT_GT(cv::norm(a.depth, c.depth, cv::NORM_INF), 0.0);
}

TEST(SensorProfile, ExtrinsicErrorHasTheStatedSizeAndPivots) {
  const SensorProfile p = NamedSensorProfile("structured-light");
  const Eigen::Vector3d pivot(0.1, -0.2, 0);
  double t2 = 0, r2 = 0;
  constexpr int kDraws = 2000;
  Rng rng = MakeRng(11);
  for (int i = 0; i < kDraws; ++i) {
    const geometry::RigidTransform X = DrawExtrinsicError(p, pivot, rng);
    t2 += (X * pivot - pivot).squaredNorm();
    r2 += std::pow(Eigen::AngleAxisd(X.linear()).angle(), 2);
  }
  EXPECT_NEAR(std::sqrt(t2 / kDraws), p.extrinsic_translation, 0.05 * p.extrinsic_translation) << "the pivot moves by the translation alone";
  EXPECT_NEAR(std::sqrt(r2 / kDraws), p.extrinsic_rotation, 0.05 * p.extrinsic_rotation);
  EXPECT_TRUE(DrawExtrinsicError(NamedSensorProfile("ideal"), pivot, rng).isApprox(geometry::RigidTransform::Identity()));
}

TEST(SensorProfile, JsonRoundTripsAndBadFieldsAreNamed) {
  const SensorProfile p = NamedSensorProfile("stereo");
  const Json j = ToJson(p);
  const SensorProfile q = SensorProfileFromJson(JsonField(j, "s.json", ""));
  EXPECT_EQ(ToJson(q), j);
  const Json over = {{"base", "structured-light"}, {"depth_noise_mm", 0.5}};
  const SensorProfile r = SensorProfileFromJson(JsonField(over, "mine.json", ""));
  EXPECT_DOUBLE_EQ(r.depth_noise, 0.5e-3);
  EXPECT_DOUBLE_EQ(r.baseline, NamedSensorProfile("structured-light").baseline) << "other fields from the base";
  const Json bad = {{"dropout", 2.0}, {"depth_noise_mm", -1}};
  EXPECT_EQ(MessageOf([&] { SensorProfileFromJson(JsonField(bad, "bad.json", "")); }),
            "bad.json: depth_noise_mm: must be in [0, 50] mm, got -1; bad.json: dropout: must be in [0, 0.99], got 2");
  const Json typo = {{"depth_nosie_mm", 1}};
  EXPECT_TRUE(Contains(MessageOf([&] { SensorProfileFromJson(JsonField(typo, "t.json", "")); }), "t.json: depth_nosie_mm: unknown field"));
  EXPECT_EQ(MessageOf([&] { NamedSensorProfile("kinect"); }), "--sensor: unknown sensor 'kinect' (known: ideal, structured-light, stereo, or a FILE.json)");
}

}  // namespace
}  // namespace form2fit::perception
