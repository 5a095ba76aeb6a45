#include "form2fit/nn/networks.h"

#include <cmath>

#include <gtest/gtest.h>
#include <opencv2/imgproc.hpp>

#include "form2fit/common/error.h"
#include "form2fit/nn/inputs.h"
#include "form2fit/perception/test/test_util.h"

namespace form2fit::nn {
namespace {

using perception::testing::MessageOf;

cv::Mat Constant(int rows, int cols, float gray, float height) { return cv::Mat(rows, cols, CV_32FC2, cv::Scalar(gray, height)); }

TEST(Networks, MapAndDescriptorOutputsHaveTheInputResolutionAtBothProfiles) {
  torch::NoGradGuard no_grad;
  for (const std::string profile : {"cpu", "paper"}) {
    const NetworkOptions o = ProfileNetworkOptions(profile);
    // A kit half of the default 360 x 232 grid at the profile's resolution.
    const int rows = 360 / o.downsample, cols = 232 / o.downsample;
    Fcn map = MakeMapNetwork(o);
    map->eval();
    const torch::Tensor x = Normalise(InputTensor({Constant(rows, cols, 0.5f, 0.01f)}), Normalisation{}, o.channels_last);
    EXPECT_EQ(map(x).sizes(), (std::vector<int64_t>{1, 1, rows, cols})) << profile;
    Fcn match = MakeMatchingNetwork(o);
    match->eval();
    EXPECT_EQ(match(x).sizes(), (std::vector<int64_t>{1, o.descriptor_dim, rows, cols})) << profile;
  }
}

TEST(Networks, OddSizesComeBackAtTheirOwnResolution) {
  torch::NoGradGuard no_grad;
  NetworkOptions o = ProfileNetworkOptions("cpu");
  o.base_channels = 4;
  Fcn net = MakeMapNetwork(o);
  net->eval();
  const torch::Tensor x = InputTensor({Constant(45, 29, 0, 0), Constant(45, 29, 1, 0.02f)});
  EXPECT_EQ(net(Normalise(x, Normalisation{}, true)).sizes(), (std::vector<int64_t>{2, 1, 45, 29}));
}

TEST(Networks, PaperBackboneHasTheOriginalSize) {
  Fcn net = MakeMapNetwork(ProfileNetworkOptions("paper"));
  // The original implementation's backbone: about 7.3 M parameters.
  const int64_t n = ParameterCount(*net);
  EXPECT_GT(n, 7.0e6);
  EXPECT_LT(n, 7.6e6);
}

/// The cpu profile, narrower: what the growth tests start from.
NetworkOptions SmallCpuOptions() {
  NetworkOptions o = ProfileNetworkOptions("cpu");
  o.base_channels = 4;
  o.descriptor_dim = 6;
  return o;
}

TEST(Networks, APixelsDescriptorDoesNotDependOnHowFarTheImageExtends) {
  // A fully convolutional network must describe a pixel by what is around it, not by the size of
  // the image it sits in: the kit window is forwarded alone at planning time (any even size) and
  // inside the larger training canvas in training. 122 pixels halve to an odd 61, which pools to
  // 31 (ceil mode), the same as 124 does: interpolating 31 back to 61 stretched every feature by
  // 62 / 61 about the image's corner (by about one network pixel in the middle), so the same
  // window gave other descriptors than in training. Away from the right and bottom edges (beyond
  // the receptive field's reach of about 50 pixels) both sizes must agree.
  torch::NoGradGuard no_grad;
  torch::manual_seed(5);
  Fcn net = MakeMatchingNetwork(SmallCpuOptions());
  net->eval();
  const torch::Tensor big = torch::randn({1, kInputChannels, 124, 124});
  const torch::Tensor alone = net(big.narrow(2, 0, 122).narrow(3, 0, 122).contiguous());
  const torch::Tensor inside = net(big);
  const auto interior = [](const torch::Tensor& t) { return t.narrow(2, 0, 60).narrow(3, 0, 60); };
  // The same arithmetic on the same values: equal to float precision (the stretched upsampling
  // was 4e-4 off here, with descriptors spread over 0.3).
  EXPECT_LT((interior(alone) - interior(inside)).abs().max().item<float>(), 1e-6f);
  // And the descriptors do vary over the region (the comparison is not of constants).
  EXPECT_GT((interior(inside) - interior(inside).mean()).abs().max().item<float>(), 1e-2f);
}

TEST(Networks, AGrownNetworkComputesTheSameUntilItsSkipConnectionsLearn) {
  perception::testing::TempDir dir("nn_grow");
  const NetworkOptions plain = SmallCpuOptions();
  NetworkOptions skips = plain;
  skips.skip_connections = true;
  torch::manual_seed(3);
  Fcn old_net = MakeMatchingNetwork(plain);
  // Some non-trivial batch-norm statistics to carry over.
  cv::Mat ramp(37, 29, CV_32FC2);
  for (int r = 0; r < ramp.rows; ++r)
    for (int c = 0; c < ramp.cols; ++c) ramp.at<cv::Vec2f>(r, c) = cv::Vec2f(static_cast<float>((r * 7 + c * 3) % 11) / 10.f, 0.001f * (r % 5));
  const torch::Tensor x = Normalise(InputTensor({ramp, Constant(37, 29, 0.3f, 0.02f)}), Normalisation{}, true);
  old_net(x);
  SaveNetwork(old_net, dir.path() / "m.pt");
  Fcn grown = MakeMatchingNetwork(skips);
  EXPECT_GT(ParameterCount(*grown), ParameterCount(*old_net));
  GrowFrom(grown, skips, dir.path() / "m.pt", plain);
  {
    torch::NoGradGuard no_grad;
    old_net->eval();
    grown->eval();
    EXPECT_TRUE(torch::allclose(old_net(x), grown(x), 1e-6, 1e-6));
  }
  // The skip connections get gradients (they are not stuck at zero), and one step changes the output.
  grown->train();
  const torch::Tensor target = torch::randn_like(grown(x));
  torch::optim::SGD opt(grown->parameters(), 0.1);
  opt.zero_grad();
  (grown(x) - target).pow(2).mean().backward();
  EXPECT_GT(grown->skip_full->weight.grad().abs().sum().item<double>(), 0);
  EXPECT_GT(grown->skip_half->weight.grad().abs().sum().item<double>(), 0);
  opt.step();
  EXPECT_GT(grown->skip_full->weight.abs().sum().item<double>(), 0);
  // What may grow into what.
  std::string why;
  EXPECT_TRUE(CanGrow(plain, skips));
  EXPECT_TRUE(CanGrow(skips, skips));
  EXPECT_FALSE(CanGrow(skips, plain, &why));
  EXPECT_EQ(why, "it has skip connections, this run's network has none");
  NetworkOptions wider = skips;
  wider.base_channels = 8;
  EXPECT_FALSE(CanGrow(plain, wider, &why));
  Fcn other = MakeMatchingNetwork(wider);
  EXPECT_NE(MessageOf([&] { GrowFrom(other, wider, dir.path() / "m.pt", plain); }).find("m.pt: cannot start from these weights: its network options"),
            std::string::npos);
}

/// A heightmap half with detail finer than the cpu profile's 4 mm pixel: a ramp of gray and a
/// few raised cells, some of them single cells.
perception::Heightmap DetailedHalf(int rows, int cols) {
  perception::Heightmap h;
  h.gray = cv::Mat(rows, cols, CV_8UC1);
  h.height = cv::Mat::zeros(rows, cols, CV_32FC1);
  for (int r = 0; r < rows; ++r)
    for (int c = 0; c < cols; ++c) h.gray.at<uint8_t>(r, c) = static_cast<uint8_t>((r * 13 + c * 7) % 251);
  h.height(cv::Rect(20, 30, 24, 18)) = 0.02f;
  h.height.at<float>(35, 27) = 0.03f;
  h.height.at<float>(36, 27) = 0.01f;
  h.height.at<float>(50, 41) = 0.025f;
  return h;
}

TEST(Networks, AGrownFineInputNetworkComputesOnTheHeightmapCellsWhatTheOldOneDidOnTheirMeans) {
  perception::testing::TempDir dir("nn_grow_fine");
  const NetworkOptions plain = SmallCpuOptions();
  NetworkOptions fine = plain;
  fine.fine_input = true;
  const perception::Heightmap half = DetailedHalf(72, 64);
  const cv::Mat coarse = NetworkInput(half, 2), cells = NetworkInput(half, 1);
  const torch::Tensor x = Normalise(InputTensor({coarse}), Normalisation{}, true);
  const torch::Tensor xf = Normalise(InputTensor({cells}), Normalisation{}, true);
  torch::manual_seed(5);
  Fcn old_net = MakeMatchingNetwork(plain);
  old_net(x);  // batch-norm statistics to carry over
  SaveNetwork(old_net, dir.path() / "m.pt");
  Fcn grown = MakeMatchingNetwork(fine);
  ASSERT_TRUE(grown->fine_stem);
  GrowFrom(grown, fine, dir.path() / "m.pt", plain);
  {
    torch::NoGradGuard no_grad;
    old_net->eval();
    grown->eval();
    // The network pixel stays the profile's: 36 x 32 descriptors from 72 x 64 cells.
    EXPECT_EQ(grown(xf).sizes(), (std::vector<int64_t>{1, 6, 36, 32}));
    EXPECT_TRUE(torch::allclose(old_net(x), grown(xf), 1e-5, 1e-5));
  }
  // The stem's weights on the learned channels get gradients, and after a step the fine stem does.
  grown->train();
  const torch::Tensor target = torch::randn({1, 6, 36, 32});
  torch::optim::SGD opt(grown->parameters(), 0.1);
  for (int step = 0; step < 2; ++step) {
    opt.zero_grad();
    (grown(xf) - target).pow(2).mean().backward();
    const torch::Tensor grad = step == 0 ? grown->stem->weight.grad().narrow(1, kInputChannels, kFineChannels) : grown->fine_stem->weight.grad();
    EXPECT_GT(grad.abs().sum().item<double>(), 0) << (step == 0 ? "the stem's weights on the learned channels" : "the fine stem");
    opt.step();
  }
  // The map networks have no fine stem whatever the options say.
  EXPECT_FALSE(MakeMapNetwork(fine)->fine_stem);
  std::string why;
  EXPECT_TRUE(CanGrow(plain, fine));
  EXPECT_FALSE(CanGrow(fine, plain, &why));
  EXPECT_EQ(why, "it has fine inputs, this run's network has none");
  NetworkOptions odd = fine;
  odd.downsample = 3;
  EXPECT_NE(MessageOf([&] { MakeMatchingNetwork(odd); }).find("fine_input needs an even downsample"), std::string::npos);
}

TEST(KitWindow, TheScaledWindowOnTheHeightmapCellsAveragesToTheWindow) {
  // The window on the cells, averaged over 2 x 2 blocks, is exactly the window on the network
  // pixels: the same pixels, turned about the same point.
  const perception::Heightmap half = DetailedHalf(72, 64);
  const cv::Mat coarse = NetworkInput(half, 2), cells = NetworkInput(half, 1);
  const KitWindow w = FindKitWindow(coarse);
  const cv::Mat fine_window = CropKitWindow(cells, ScaledWindow(w, 2));
  ASSERT_EQ(fine_window.rows, 2 * w.size);
  cv::Mat averaged;
  cv::resize(fine_window, averaged, cv::Size(w.size, w.size), 0, 0, cv::INTER_AREA);
  EXPECT_LT(cv::norm(averaged, CropKitWindow(coarse, w), cv::NORM_INF), 1e-6);
  // And a window reaching past the half (zero there) stays aligned.
  KitWindow edge = w;
  edge.centre = Eigen::Vector2d(4, 6);
  cv::resize(CropKitWindow(cells, ScaledWindow(edge, 2)), averaged, cv::Size(edge.size, edge.size), 0, 0, cv::INTER_AREA);
  EXPECT_LT(cv::norm(averaged, CropKitWindow(coarse, edge), cv::NORM_INF), 1e-6);
}

TEST(Rotation, ABrightPixelLandsWhereRotatePointSays) {
  const int rows = 40, cols = 30;
  for (const double angle : {M_PI / 2, -M_PI / 2, M_PI, 3 * 2 * M_PI / 20, 0.7}) {
    cv::Mat img = Constant(rows, cols, 0, 0);
    const Eigen::Vector2d rc(12.5, 20.5);  // centre of cell (12, 20)
    img.at<cv::Vec2f>(12, 20) = cv::Vec2f(1, 0);
    const torch::Tensor out = RotateImages(InputTensor({img}), {angle});
    const torch::Tensor gray = out[0][0].contiguous();
    const int64_t best = gray.reshape({-1}).argmax().item<int64_t>();
    const Eigen::Vector2d expect = RotatePoint(rc, angle, rows, cols);
    EXPECT_NEAR(best / cols + 0.5, expect.x(), 0.75) << angle;
    EXPECT_NEAR(best % cols + 0.5, expect.y(), 0.75) << angle;
  }
}

TEST(Rotation, QuarterTurnIsCounterClockwiseInColRow) {
  // (x, y) = (col, row): a point right of the centre goes to below it (+y) after +90 degrees.
  const Eigen::Vector2d moved = RotatePoint({10, 15}, M_PI / 2, 20, 20);  // centre (10, 10)
  EXPECT_NEAR(moved.x(), 15, 1e-9);
  EXPECT_NEAR(moved.y(), 10, 1e-9);
}

/// An asymmetric L drawn by filling the cells whose centre lies in the shape after turning it by
/// `angle` about the image centre (the labels' convention: counter-clockwise in (col, row)).
cv::Mat DrawL(int size, double angle) {
  cv::Mat img = Constant(size, size, 0, 0);
  const double c = size / 2.0;
  for (int r = 0; r < size; ++r)
    for (int col = 0; col < size; ++col) {
      // Inverse map: the point of the unturned shape that lands here.
      const double dx = col + 0.5 - c, dy = r + 0.5 - c;
      const double x = std::cos(angle) * dx + std::sin(angle) * dy, y = -std::sin(angle) * dx + std::cos(angle) * dy;
      const bool bar = x >= -9 && x < -3 && y >= -10 && y < 10, foot = x >= -3 && x < 9 && y >= 4 && y < 10;
      if (bar || foot) img.at<cv::Vec2f>(r, col) = cv::Vec2f(x < -6 ? 0.9f : 0.6f, 0.02f);
    }
  return img;
}

TEST(Rotation, TurningTheKitByKStepsMovesTheBestMatchToIndexK) {
  // Any fixed network maps equal inputs to equal descriptors, so the kit rotation whose image
  // equals the object view must give the lowest descriptor distance: this checks the sign and
  // centre of RotateImages against the convention the labels use.
  torch::NoGradGuard no_grad;
  NetworkOptions o = ProfileNetworkOptions("cpu");
  o.base_channels = 4;
  o.descriptor_dim = 8;
  torch::manual_seed(5);
  Fcn net = MakeMatchingNetwork(o);
  net->eval();
  const int size = 48, R = 20;
  const cv::Mat kit = DrawL(size, 0.0);
  std::vector<double> angles(R);
  for (int k = 0; k < R; ++k) angles[k] = RotationAngle(k, R);
  const torch::Tensor kit_desc = net(Normalise(RotateImages(InputTensor(std::vector<cv::Mat>(R, kit)), angles), Normalisation{}, true));
  for (const int k : {0, 3, 7, 13, 19}) {
    const cv::Mat object = DrawL(size, RotationAngle(k, R));
    const torch::Tensor obj_desc = net(Normalise(InputTensor({object}), Normalisation{}, true));
    const torch::Tensor dist = (kit_desc - obj_desc).pow(2).sum({1, 2, 3});  // [R]
    EXPECT_EQ(dist.argmin().item<int64_t>(), k);
  }
}

TEST(Inputs, NetworkInputAveragesBlocksAndRejectsBadHeightmaps) {
  perception::Heightmap hm;
  hm.gray = cv::Mat(4, 6, CV_8UC1, cv::Scalar(255));
  hm.height = cv::Mat(4, 6, CV_32FC1, cv::Scalar(0.0f));
  hm.height(cv::Rect(0, 0, 1, 1)).setTo(0.04f);
  const cv::Mat in = NetworkInput(hm, 2);
  ASSERT_EQ(in.size(), cv::Size(3, 2));
  EXPECT_FLOAT_EQ(in.at<cv::Vec2f>(0, 0)[0], 1.0f);
  EXPECT_FLOAT_EQ(in.at<cv::Vec2f>(0, 0)[1], 0.01f);
  EXPECT_FLOAT_EQ(in.at<cv::Vec2f>(1, 2)[1], 0.0f);
  EXPECT_NE(MessageOf([&] { NetworkInput(hm, 4); }).find("cannot be downsampled by 4"), std::string::npos);
  hm.height.at<float>(2, 3) = std::nanf("");
  EXPECT_EQ(MessageOf([&] { NetworkInput(hm, 2); }), "network input: the heightmap holds a NaN or infinite height");
}

TEST(Inputs, InputTensorRejectsMixedSizes) {
  EXPECT_NE(MessageOf([&] { InputTensor({Constant(4, 4, 0, 0), Constant(4, 6, 0, 0)}); }).find("image 1 is 4x6"), std::string::npos);
}

TEST(Options, UnknownProfileNamesTheFlag) {
  EXPECT_EQ(MessageOf([] { ProfileNetworkOptions("gpu"); }), "--profile: unknown profile \"gpu\" (cpu or paper)");
}

TEST(Options, NearestRotationWrapsAndRounds) {
  EXPECT_EQ(NearestRotation(0.0, 20), 0);
  EXPECT_EQ(NearestRotation(M_PI / 10 * 0.6, 20), 1);
  EXPECT_EQ(NearestRotation(-M_PI / 10, 20), 19);
  EXPECT_EQ(NearestRotation(2 * M_PI - 0.01, 20), 0);
  EXPECT_EQ(NearestRotation(M_PI, 20), 10);
}

TEST(KitWindow, TheTightWindowOfATurnedKitIsNarrowerAndStillCoversItAtEveryTurn) {
  // A 40 x 24 plate turned 45 degrees: its bounding box's diagonal overstates what any turn about
  // the centre needs; the tight window is the plate's own diagonal (plus the margin).
  cv::Mat half(120, 100, CV_32FC2, cv::Scalar(0, 0));
  const Eigen::Vector2d centre(60, 50);
  const double a = M_PI / 4;
  std::vector<Eigen::Vector2i> raised;
  for (int r = 0; r < half.rows; ++r)
    for (int c = 0; c < half.cols; ++c) {
      const Eigen::Vector2d d = Eigen::Vector2d(r + 0.5, c + 0.5) - centre;
      const double u = std::cos(a) * d.x() + std::sin(a) * d.y(), v = -std::sin(a) * d.x() + std::cos(a) * d.y();
      if (std::abs(u) <= 20 && std::abs(v) <= 12) half.at<cv::Vec2f>(r, c) = cv::Vec2f(0.5f, 0.02f), raised.emplace_back(r, c);
    }
  const KitWindow loose = FindKitWindow(half), tight = FindKitWindow(half, true);
  EXPECT_EQ(tight.centre, loose.centre);
  EXPECT_LT(tight.size, 0.8 * loose.size);
  EXPECT_LE(tight.size, static_cast<int>(std::ceil(std::hypot(40, 24))) + 2 * kKitWindowMargin + 4);
  for (int k = 0; k < 20; ++k)
    for (const Eigen::Vector2i& p : raised)
      for (const Eigen::Vector2d& corner : {Eigen::Vector2d(p.x(), p.y()), Eigen::Vector2d(p.x() + 1, p.y() + 1),
                                            Eigen::Vector2d(p.x(), p.y() + 1), Eigen::Vector2d(p.x() + 1, p.y())}) {
        const Eigen::Vector2d q = RotatePoint(tight.ToWindow(corner), RotationAngle(k, 20), tight.size, tight.size);
        ASSERT_GE(q.minCoeff(), 0) << k;
        ASSERT_LE(q.maxCoeff(), tight.size) << k;
      }
  // Square to the grid, the two are the same window; nothing raised, the whole half for both.
  cv::Mat square(90, 58, CV_32FC2, cv::Scalar(0, 0));
  square(cv::Rect(10, 20, 30, 24)).setTo(cv::Scalar(0.5, 0.02));
  EXPECT_EQ(FindKitWindow(square, true).size, FindKitWindow(square).size);
  const cv::Mat flat(90, 58, CV_32FC2, cv::Scalar(0, 0));
  EXPECT_EQ(FindKitWindow(flat, true).size, FindKitWindow(flat).size);
}

}  // namespace
}  // namespace form2fit::nn

namespace form2fit::nn {
namespace {

TEST(KitWindow, CoversTheRaisedPixelsAtEveryRotationAndCropsThemExactly) {
  cv::Mat half(90, 58, CV_32FC2, cv::Scalar(0, 0));
  half(cv::Rect(40, 60, 12, 20)).setTo(cv::Scalar(0.5, 0.02));  // cols 40-51, rows 60-79, near a corner
  half.at<cv::Vec2f>(70, 45) = cv::Vec2f(0.9f, 0.03f);
  const KitWindow w = FindKitWindow(half);
  EXPECT_EQ(w.size % 2, 0);
  EXPECT_GE(w.size, static_cast<int>(std::hypot(20, 12)));
  const cv::Mat crop = CropKitWindow(half, w);
  ASSERT_EQ(crop.size(), cv::Size(w.size, w.size));
  const Eigen::Vector2d u = w.ToWindow({70.5, 45.5});
  EXPECT_FLOAT_EQ(crop.at<cv::Vec2f>(static_cast<int>(u.x()), static_cast<int>(u.y()))[1], 0.03f);
  EXPECT_EQ(w.FromWindow(u), Eigen::Vector2d(70.5, 45.5));
  // Every raised pixel stays inside the window at every rotation.
  for (int k = 0; k < 20; ++k)
    for (const Eigen::Vector2d& corner : {Eigen::Vector2d(60, 40), Eigen::Vector2d(80, 52), Eigen::Vector2d(60, 52), Eigen::Vector2d(80, 40)}) {
      const Eigen::Vector2d p = RotatePoint(w.ToWindow(corner), RotationAngle(k, 20), w.size, w.size);
      EXPECT_GE(p.minCoeff(), 0);
      EXPECT_LE(p.maxCoeff(), w.size);
    }
  // Outside the half is the table.
  EXPECT_EQ(crop.at<cv::Vec2f>(w.size - 1, w.size - 1)[1], 0.0f);
}

}  // namespace
}  // namespace form2fit::nn
