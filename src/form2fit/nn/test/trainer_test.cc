#include "form2fit/nn/trainer.h"

#include <algorithm>
#include <cmath>
#include <fstream>
#include <string>
#include <utility>
#include <vector>

#include <gtest/gtest.h>

#include "form2fit/common/data_dir.h"
#include "form2fit/common/error.h"
#include "form2fit/data/time_reversal.h"
#include "form2fit/nn/inputs.h"
#include "form2fit/nn/losses.h"
#include "form2fit/nn/model.h"
#include "form2fit/nn/networks.h"
#include "form2fit/nn/test/synthetic_dataset.h"
#include "form2fit/nn/training_data.h"
#include "form2fit/perception/heightmap_shadows.h"
#include "form2fit/perception/sensor_profile.h"
#include "form2fit/perception/test/test_util.h"

namespace form2fit::nn {
namespace {

namespace fs = std::filesystem;
using perception::testing::Contains;
using perception::testing::MessageOf;
using perception::testing::TempDir;
using testing::kPick;

NetworkOptions Tiny() {
  NetworkOptions o = ProfileNetworkOptions("cpu");
  o.base_channels = 4;
  o.descriptor_dim = 8;
  return o;
}

TrainConfig TinyConfig(const fs::path& data, const fs::path& out) {
  TrainConfig c;
  c.data = {data};
  c.out = out;
  c.network = Tiny();
  c.train = ProfileTrainOptions("cpu");
  c.train.steps = 6;
  c.train.batch = 2;
  c.train.checkpoint_every = 2;
  c.train.valid_every = 3;
  c.train.threads = 1;
  c.train.loss.matches = 32;
  c.train.loss.non_matches = 64;
  c.progress = false;
  return c;
}

class SyntheticData : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    dir_ = new TempDir("nn_data");
    testing::WriteSyntheticDataset(dir_->path() / "ds", 10);
  }
  static void TearDownTestSuite() { delete dir_; }
  static fs::path data() { return dir_->path() / "ds"; }
  static TempDir* dir_;
};
TempDir* SyntheticData::dir_ = nullptr;

TEST_F(SyntheticData, TrainingSetHoldsTheTimeReversedLabelsOfEveryStep) {
  const TrainingSet set = LoadTrainingSet({data()}, 2);
  ASSERT_EQ(set.suction.size(), 20u);  // kit before + object after per step
  ASSERT_EQ(set.place.size(), 20u);    // the full kit + the kit after, per one-step sequence
  ASSERT_EQ(set.matching.size(), 10u);
  const MapSample& kit = set.suction[0];
  EXPECT_TRUE(kit.kit_half);
  ASSERT_EQ(kit.positives.size(), 1u);
  EXPECT_EQ(kit.positives[0], kPick);
  ASSERT_EQ(kit.negatives.size(), 1u);  // the failed attempt
  EXPECT_EQ(kit.input.size(), cv::Size(32, 32));
  EXPECT_TRUE(kit.valid.at<uint8_t>(static_cast<int>(kPick.x() / 2), static_cast<int>(kPick.y() / 2)));
  EXPECT_FALSE(kit.valid.at<uint8_t>(7, 7));           // the failed attempt lies off the object
  EXPECT_EQ(cv::countNonZero(set.place[0].valid), 0);  // full kit: nowhere to place
  EXPECT_TRUE(set.place[1].strict.at<uint8_t>(static_cast<int>(kPick.x() / 2), static_cast<int>(kPick.y() / 2)));
  const MatchSample& m = set.matching[0];
  ASSERT_GT(m.correspondences.size(), 20u);
  int on_object = 0;
  for (const auto& [kit_rc, object_rc] : m.correspondences) {
    EXPECT_TRUE(testing::InL(kit_rc.x(), kit_rc.y()));
    const Eigen::Vector2d u = ToNetworkRc(object_rc, 2);
    on_object += m.object.at<cv::Vec2f>(static_cast<int>(u.x()), static_cast<int>(u.y()))[1] > 0.005f;
  }
  EXPECT_GT(on_object, 0.9 * m.correspondences.size());
}

TEST_F(SyntheticData, AugmentationMovesTheKitImageAndTheLabelsTogether) {
  const TrainingSet set = LoadTrainingSet({data()}, 2);
  const geometry::Workspace ws(testing::SmallWorkspace());
  const MatchSample& m = set.matching[0];
  const MatchSample a = AugmentMatchSample(m, ws, 2, M_PI / 2, Eigen::Vector2d(4, -2));
  EXPECT_NEAR(a.theta, m.theta - M_PI / 2, 1e-12);
  ASSERT_EQ(a.correspondences.size(), m.correspondences.size());
  // Every kit end lands in the empty hole of the turned image: the floor, lower than the plate.
  int on_floor = 0;
  for (const auto& [kit_rc, object_rc] : a.correspondences) {
    const Eigen::Vector2d u = ToNetworkRc(kit_rc, 2);
    on_floor += a.kit.at<cv::Vec2f>(static_cast<int>(u.x()), static_cast<int>(u.y()))[1] < 0.02f;
  }
  EXPECT_GT(on_floor, 0.9 * a.correspondences.size());
  const MapSample& place = set.place[1];
  const MapSample p = AugmentMapSample(place, ws, 2, M_PI / 2, Eigen::Vector2d(4, -2));
  ASSERT_EQ(p.positives.size(), 1u);
  const Eigen::Vector2d u = ToNetworkRc(p.positives[0], 2);
  EXPECT_TRUE(p.strict.at<uint8_t>(static_cast<int>(u.x()), static_cast<int>(u.y())));
}

TEST(RecastShadows, ShadowedPixelsReadTheShadowsFarEndOrTheLowestSeenPixelWithinTheFillRadius) {
  // The small workspace's kit half at 4 mm pixels (32 x 32): a 60 mm plate with a pocket (rows and
  // columns 8-23) down to a 10 mm floor, a 120 mm tower (columns 24-25) at its +x side, and a
  // 120 mm wall (rows 22-31, columns 2-3) near the half's -x edge.
  const geometry::Workspace ws(testing::SmallWorkspace());
  cv::Mat input(32, 32, CV_32FC2, cv::Scalar(0.45f, 0.060f));
  input(cv::Rect(8, 8, 16, 16)).setTo(cv::Scalar(0.30f, 0.010f));
  input(cv::Rect(24, 8, 2, 16)).setTo(cv::Scalar(0.90f, 0.120f));
  input(cv::Rect(2, 22, 2, 10)).setTo(cv::Scalar(0.90f, 0.120f));
  const cv::Mat before = input.clone();
  // A projector 0.3 m along +x of a camera 1 m above the pocket, level with row 16.
  const Eigen::Vector3d viewpoint = Eigen::Vector3d(ws.CellCenter(32.5, 32.5).x() + 0.30, ws.CellCenter(32.5, 32.5).y(), 1.0);
  const cv::Mat height = [&] {
    cv::Mat h;
    cv::extractChannel(before, h, 1);
    return h;
  }();
  const cv::Mat shadow = perception::HeightmapShadows(height, ws.CellCenter(0.5, 0.5), 0.004, viewpoint);
  RecastShadows(input, ws, 2, viewpoint);
  // Row 16: the tower's shadow covers the pocket's floor from the tower to about 64 mm away
  // (column 16), longer than the fill's radius (3 heightmap cells, 2 pixels). Every pixel of it
  // reads the floor where the shadow ends, the pixels beside the tower included (the window
  // there sees only the tower's top).
  const cv::Vec2f floor(0.30f, 0.010f), tower(0.90f, 0.120f);
  int dark = 0;
  for (int c = 8; c < 24; ++c) {
    dark += shadow.at<uint8_t>(16, c) != 0;
    EXPECT_EQ(input.at<cv::Vec2f>(16, c), floor) << c;
  }
  ASSERT_GE(dark, 5);
  // Row 27: the wall's shadow runs off the half's edge, so there is no far end, and the window
  // sees only the wall's top: its lowest seen pixel.
  for (int c = 0; c < 2; ++c) {
    ASSERT_TRUE(shadow.at<uint8_t>(27, c)) << c;
    EXPECT_EQ(input.at<cv::Vec2f>(27, c), tower) << c;
  }
  // The plate's, the tower's and the wall's tops are seen; unshadowed pixels keep their values.
  for (int c = 0; c < 32; ++c) EXPECT_EQ(input.at<cv::Vec2f>(2, c), before.at<cv::Vec2f>(2, c)) << c;
  EXPECT_EQ(input.at<cv::Vec2f>(16, 24), tower);
  EXPECT_EQ(input.at<cv::Vec2f>(27, 2), tower);
  for (int r = 0; r < 32; ++r)
    for (int c = 0; c < 32; ++c)
      if (!shadow.at<uint8_t>(r, c)) {
        ASSERT_EQ(input.at<cv::Vec2f>(r, c), before.at<cv::Vec2f>(r, c)) << r << "," << c;
      }
  cv::Mat one_channel = input.reshape(1);
  EXPECT_THROW(RecastShadows(one_channel, ws, 2, viewpoint), InputError);
}

TEST(RecastShadows, TheTrainersTurnedKitsGetTheirDatasetSensorsShadows) {
  TempDir dir("nn_recast");
  geometry::RigidTransform X_WC = geometry::RigidTransform::Identity();
  X_WC.linear() << 1, 0, 0, 0, -1, 0, 0, 0, -1;
  X_WC.translation() = Eigen::Vector3d(0, 0, 1.0);
  auto camera = [&](const std::string& sensor) {
    return Json{{"X_WC", geometry::ToJson(X_WC)}, {"sensor", perception::ToJson(perception::NamedSensorProfile(sensor))}};
  };
  testing::WriteSyntheticDataset(dir.path() / "structured", 4, 3, camera("structured-light"));
  testing::WriteSyntheticDataset(dir.path() / "ideal", 4, 3, camera("ideal"));
  testing::WriteSyntheticDataset(dir.path() / "none", 4, 3);
  const TrainingSet set = LoadTrainingSet({dir.path() / "structured", dir.path() / "ideal", dir.path() / "none"}, 2);
  for (const MatchSample& m : set.matching) {
    if (m.source == 0) {
      ASSERT_TRUE(m.viewpoint_W.has_value());
      EXPECT_TRUE(m.viewpoint_W->isApprox(Eigen::Vector3d(0.30, 0, 1.0)));
    } else {
      EXPECT_FALSE(m.viewpoint_W.has_value()) << m.source;  // no baseline, or no sensor recorded
    }
  }
  for (const MapSample& m : set.place) EXPECT_EQ(m.viewpoint_W.has_value(), m.source == 0);
  const geometry::Workspace ws(testing::SmallWorkspace());
  TrainOptions o = ProfileTrainOptions("cpu");
  int differ = 0;
  for (const MatchSample& m : set.matching) {
    Rng a = MakeRng(5, m.source), b = MakeRng(5, m.source);
    o.recast_shadows = false;
    const MatchSample plain = RandomAugment(m, ws, 2, o, a);
    o.recast_shadows = true;
    const MatchSample recast = RandomAugment(m, ws, 2, o, b);
    EXPECT_EQ(plain.theta, recast.theta);  // the same draw
    const int changed = cv::countNonZero(cv::Mat(cv::abs(plain.kit - recast.kit)).reshape(1) > 1e-6);
    if (m.source == 0)
      differ += changed > 0;
    else
      EXPECT_EQ(changed, 0) << m.source;
  }
  EXPECT_GT(differ, 0);  // the kit's walls cast shadows on its turned image
}

TEST_F(SyntheticData, TheObjectWindowKeepsEveryObjectEndOnTheSameInputInsideTheHalf) {
  // TrainOptions::tight_canvas: the object half cut about the object, the object ends moved with it.
  const TrainingSet set = LoadTrainingSet({data()}, 2);
  const MatchSample& m = set.matching[0];
  ASSERT_FALSE(m.correspondences.empty());
  const int rows = m.object.rows / 2, cols = m.object.cols / 2;
  const MatchSample cut = CropObjectWindow(m, rows, cols, 2);
  ASSERT_EQ(cut.object.size(), cv::Size(cols, rows));
  ASSERT_EQ(cut.correspondences.size(), m.correspondences.size());
  for (size_t i = 0; i < m.correspondences.size(); ++i) {
    EXPECT_EQ(cut.correspondences[i].first, m.correspondences[i].first);  // the kit ends stay
    int r0, c0, r1, c1;
    ASSERT_TRUE(PixelOf(ToNetworkRc(m.correspondences[i].second, 2), m.object.rows, m.object.cols, r0, c0));
    ASSERT_TRUE(PixelOf(ToNetworkRc(cut.correspondences[i].second, 2), rows, cols, r1, c1)) << i;
    EXPECT_EQ(cut.object.at<cv::Vec2f>(r1, c1), m.object.at<cv::Vec2f>(r0, c0)) << i;
  }
  // The object near the window's centre, when the half lets it be.
  Eigen::Vector2d mean = Eigen::Vector2d::Zero();
  for (const auto& c : cut.correspondences) mean += ToNetworkRc(c.second, 2) / static_cast<double>(cut.correspondences.size());
  Eigen::Vector2d before = Eigen::Vector2d::Zero();
  for (const auto& c : m.correspondences) before += ToNetworkRc(c.second, 2) / static_cast<double>(m.correspondences.size());
  if (before.x() > rows / 2.0 && before.x() < m.object.rows - rows / 2.0) {
    EXPECT_NEAR(mean.x(), rows / 2.0, 0.5);
  }
  if (before.y() > cols / 2.0 && before.y() < m.object.cols - cols / 2.0) {
    EXPECT_NEAR(mean.y(), cols / 2.0, 0.5);
  }
  // No correspondences: the same size, about the half's middle.
  MatchSample none = m;
  none.correspondences.clear();
  const MatchSample middle = CropObjectWindow(none, rows, cols, 2);
  ASSERT_EQ(middle.object.size(), cv::Size(cols, rows));
  EXPECT_EQ(middle.object.at<cv::Vec2f>(0, 0), m.object.at<cv::Vec2f>((m.object.rows - rows + 1) / 2, (m.object.cols - cols + 1) / 2));
  // No smaller than the half: unchanged.
  const MatchSample whole = CropObjectWindow(m, m.object.rows + 10, m.object.cols, 2);
  EXPECT_EQ(whole.object.size(), m.object.size());
  EXPECT_EQ(whole.correspondences, m.correspondences);
}

TEST(Training, OneSmallBatchIsOverfit) {
  torch::manual_seed(1);
  Fcn net = MakeMapNetwork(Tiny());
  torch::optim::Adam opt(net->parameters(), torch::optim::AdamOptions(1e-2));
  cv::Mat img(32, 32, CV_32FC2, cv::Scalar(0.2, 0.0));
  img(cv::Rect(10, 12, 8, 6)).setTo(cv::Scalar(0.8, 0.02));
  const torch::Tensor x = Normalise(InputTensor({img}), Normalisation{0.3, 0.2, 0.005, 0.01}, true);
  PixelLabels labels;
  for (int r = 13; r < 17; ++r) labels.Add(r * 32 + 13, true);
  for (int i = 0; i < 32; ++i) labels.Add(i * 32 + (i * 7) % 9, false);
  double first = 0, last = 0;
  for (int step = 0; step < 80; ++step) {
    const torch::Tensor loss = PixelBceLoss(net(x), labels);
    opt.zero_grad();
    loss.backward();
    opt.step();
    if (step == 0) first = loss.item<double>();
    last = loss.item<double>();
  }
  EXPECT_LT(last, first / 20) << first << " -> " << last;
}

TEST(Training, SavedAndLoadedNetworksGiveTheSameOutputs) {
  TempDir dir("nn_save");
  torch::manual_seed(2);
  Fcn a = MakeMatchingNetwork(Tiny());
  a->eval();
  SaveNetwork(a, dir.path() / "m.pt");
  torch::manual_seed(3);
  Fcn b = MakeMatchingNetwork(Tiny());
  b->eval();
  const torch::Tensor x = Normalise(torch::rand({1, 2, 32, 32}), Normalisation{}, true);
  torch::NoGradGuard no_grad;
  EXPECT_FALSE(torch::allclose(a(x), b(x)));
  LoadNetwork(b, dir.path() / "m.pt");
  b->eval();
  EXPECT_TRUE(torch::equal(a(x), b(x)));
}

/// Outputs of every network of a model on a fixed input, for comparing runs.
torch::Tensor Fingerprint(const fs::path& model_dir) {
  const Model m = Model::Load(model_dir);
  perception::Heightmap half = data::testing::Empty(geometry::Workspace(testing::SmallWorkspace())).Columns(0, 64);
  data::testing::Fill(half, 20, 40, 20, 40, 0.02f, 150);
  const cv::Mat s = m.SuctionLogits(half), p = m.PlaceLogits(half);
  const DescriptorMap d = m.ObjectDescriptors(half);
  std::vector<float> all(s.begin<float>(), s.end<float>());
  all.insert(all.end(), p.begin<float>(), p.end<float>());
  all.insert(all.end(), d.data.begin(), d.data.end());
  return torch::tensor(all);
}

TEST_F(SyntheticData, TrainWritesAModelThatLoadsAndResumeAfterAKillGivesTheSameModel) {
  TempDir dir("nn_train");
  const Json model = Train(TinyConfig(data(), dir.path() / "whole")).model;
  for (const auto* f : {"model.json", "suction.pt", "place.pt", "matching.pt", "train_log.csv"})
    EXPECT_TRUE(fs::exists(dir.path() / "whole" / f)) << f;
  EXPECT_FALSE(fs::exists(dir.path() / "whole" / "checkpoint"));
  EXPECT_EQ(model["nets"], Json({"suction", "place", "matching"}));
  EXPECT_TRUE(model["training"]["per_net"]["suction"]["valid"]["top1"].is_number());
  EXPECT_TRUE(model["training"]["per_net"]["matching"]["valid"]["rotation_within_one"].is_number());
  EXPECT_EQ(model["training"]["data"][0]["train_steps"], 8);
  const TrainResult again = TrainResult::FromModelJson(ReadJsonFile(dir.path() / "whole" / "model.json"), "model.json");
  ASSERT_EQ(again.nets.size(), 3u);
  for (const NetTraining& n : again.nets) EXPECT_EQ(n.steps, TinyConfig(data(), dir.path() / "whole").train.steps) << n.net;
  {
    std::ifstream csv(dir.path() / "whole" / "train_log.csv");
    std::string header, line;
    std::getline(csv, header);
    EXPECT_EQ(header.rfind("net,step,train_loss,seconds,top1", 0), 0u);
    int rows = 0;
    while (std::getline(csv, line)) ++rows;
    EXPECT_EQ(rows, 6);  // steps 3 and 6 of each network
  }
  const Model loaded = Model::Load(dir.path() / "whole");
  perception::Heightmap half = data::testing::Empty(geometry::Workspace(testing::SmallWorkspace())).Columns(0, 64);
  EXPECT_EQ(loaded.SuctionLogits(half).size(), cv::Size(32, 32));
  EXPECT_EQ(loaded.KitDescriptors(half).rotations.size(), 20u);

  // Killed after 9 optimiser steps: suction finished, place checkpointed at step 2 of 6.
  TrainConfig killed = TinyConfig(data(), dir.path() / "killed");
  killed.abort_after_steps = 9;
  EXPECT_THROW(Train(killed), TrainingAborted);
  EXPECT_TRUE(fs::exists(dir.path() / "killed" / "suction.pt"));
  EXPECT_TRUE(fs::exists(dir.path() / "killed" / "checkpoint" / "place_step000002.pt"));
  EXPECT_FALSE(fs::exists(dir.path() / "killed" / "model.json"));
  EXPECT_NE(MessageOf([&] { Train(TinyConfig(data(), dir.path() / "killed")); }).find("use --resume"), std::string::npos);
  TrainConfig resumed = TinyConfig(data(), dir.path() / "killed");
  resumed.resume = true;
  Train(resumed);
  EXPECT_TRUE(torch::allclose(Fingerprint(dir.path() / "whole"), Fingerprint(dir.path() / "killed"), 1e-4, 1e-5));
}

std::string FileBytes(const fs::path& p) {
  std::ifstream in(p, std::ios::binary);
  return std::string(std::istreambuf_iterator<char>(in), {});
}

/// The tiny run fine-tuning the matching network alone from `init` for `steps` steps.
TrainConfig MatchingFineTune(const fs::path& data, const fs::path& init, const fs::path& out, int steps) {
  TrainConfig c = TinyConfig(data, out);
  c.init = init;
  c.train.nets = {"matching"};
  c.train.steps = steps;
  return c;
}

TEST_F(SyntheticData, FineTuningOneNetworkCarriesTheOthersFromInit) {
  TempDir dir("nn_init");
  Train(TinyConfig(data(), dir.path() / "base"));
  TrainConfig tune = MatchingFineTune(data(), dir.path() / "base", dir.path() / "tuned", 3);
  tune.train.loss.flip_non_matches = 16;
  const Json model = Train(tune).model;
  EXPECT_EQ(model["nets"], Json({"suction", "place", "matching"}));
  EXPECT_EQ(model["training"]["per_net"]["suction"]["from_init"], (dir.path() / "base").string());
  EXPECT_TRUE(model["training"]["per_net"]["matching"]["valid"]["flip_resolved"].is_number());
  EXPECT_EQ(model["training"]["options"]["loss"]["flip_non_matches"], 16);
  for (const char* net : {"suction.pt", "place.pt"})
    EXPECT_EQ(FileBytes(dir.path() / "base" / net), FileBytes(dir.path() / "tuned" / net)) << net;
  EXPECT_NE(FileBytes(dir.path() / "base" / "matching.pt"), FileBytes(dir.path() / "tuned" / "matching.pt"));
  EXPECT_NO_THROW(Model::Load(dir.path() / "tuned"));
}

TEST_F(SyntheticData, AFineTuneGrowsSkipConnectionsAndTheCarriedNetworksComputeTheSame) {
  TempDir dir("nn_grow_train");
  Train(TinyConfig(data(), dir.path() / "base"));
  TrainConfig tune = MatchingFineTune(data(), dir.path() / "base", dir.path() / "grown", 2);
  tune.network.skip_connections = true;
  const Json model = Train(tune).model;
  EXPECT_EQ(model["network"]["skip_connections"], true);
  const Model base = Model::Load(dir.path() / "base"), grown = Model::Load(dir.path() / "grown");
  perception::Heightmap half = data::testing::Empty(geometry::Workspace(testing::SmallWorkspace())).Columns(0, 64);
  half.height(cv::Rect(10, 12, 20, 14)) = 0.02f;
  const cv::Mat a = base.SuctionLogits(half), b = grown.SuctionLogits(half);
  EXPECT_LT(cv::norm(a, b, cv::NORM_INF), 1e-5);
  // Back the other way is refused, naming the option.
  TrainConfig shrink = TinyConfig(data(), dir.path() / "shrunk");
  shrink.init = dir.path() / "grown";
  EXPECT_TRUE(Contains(MessageOf([&] { Train(shrink); }), "it has skip connections, this run's network has none"));
}

TEST_F(SyntheticData, AFineTuneGrowsFineInputsAndTheModelDescribesTheHeightmapCellsAtItsOwnPixel) {
  TempDir dir("nn_grow_fine_train");
  Train(TinyConfig(data(), dir.path() / "base"));
  TrainConfig tune = MatchingFineTune(data(), dir.path() / "base", dir.path() / "fine", 2);
  tune.network.fine_input = true;
  const Json model = Train(tune).model;
  EXPECT_EQ(model["network"]["fine_input"], true);
  EXPECT_TRUE(model["training"]["per_net"]["matching"]["valid"]["plan_rotation_within_one"].is_number());
  const Model base = Model::Load(dir.path() / "base"), fine = Model::Load(dir.path() / "fine");
  perception::Heightmap half = data::testing::Empty(geometry::Workspace(testing::SmallWorkspace())).Columns(0, 64);
  half.height(cv::Rect(10, 12, 20, 14)) = 0.02f;
  half.height(cv::Rect(17, 15, 1, 3)) = 0.03f;  // a one-cell ridge
  // Descriptors at the model's network pixel, the kit window the same as without fine inputs.
  const DescriptorMap a = base.ObjectDescriptors(half), b = fine.ObjectDescriptors(half);
  EXPECT_EQ(std::make_tuple(a.rows, a.cols, a.dim), std::make_tuple(b.rows, b.cols, b.dim));
  const KitDescriptorSet ka = base.KitDescriptors(half), kb = fine.KitDescriptors(half);
  EXPECT_EQ(ka.window.size, kb.window.size);
  EXPECT_EQ(ka.window.centre, kb.window.centre);
  ASSERT_EQ(kb.rotations.size(), ka.rotations.size());
  EXPECT_EQ(kb.rotations[3].rows, ka.rotations[3].rows);
  // The carried networks compute what they did; back the other way is refused, naming the option.
  EXPECT_LT(cv::norm(base.SuctionLogits(half), fine.SuctionLogits(half), cv::NORM_INF), 1e-5);
  TrainConfig shrink = TinyConfig(data(), dir.path() / "shrunk");
  shrink.init = dir.path() / "fine";
  EXPECT_TRUE(Contains(MessageOf([&] { Train(shrink); }), "it has fine inputs, this run's network has none"));
  TrainConfig odd = TinyConfig(data(), dir.path() / "odd");
  odd.network.fine_input = true;
  odd.network.downsample = 1;
  EXPECT_TRUE(Contains(MessageOf([&] { Train(odd); }), "--fine-input: needs a network pixel of an even number of heightmap cells"));
}

TEST(Training, TheTurnsForwardedPerPairAreTheTruthItsHalfTurnItsNeighboursAndDistinctOthers) {
  Rng rng(3);
  for (const int truth : {0, 7, 19}) {
    const std::vector<int> with = ForwardedRotations(truth, 20, 6, true, rng);
    ASSERT_EQ(with.size(), 6u);
    EXPECT_EQ(with[0], truth);
    EXPECT_EQ(with[1], (truth + 10) % 20);
    EXPECT_EQ(with[2], (truth + 19) % 20);  // the bin before, across 0
    EXPECT_EQ(with[3], (truth + 1) % 20);
    const std::vector<int> without = ForwardedRotations(truth, 20, 6, false, rng);
    EXPECT_EQ(without[0], truth);
    EXPECT_EQ(without[1], (truth + 10) % 20);
    for (const auto& subset : {with, without}) {
      std::vector<int> sorted = subset;
      std::sort(sorted.begin(), sorted.end());
      EXPECT_EQ(std::adjacent_find(sorted.begin(), sorted.end()), sorted.end()) << "a rotation twice";
      for (int k : subset) EXPECT_TRUE(k >= 0 && k < 20);
    }
  }
  // Random others differ between draws; all 20 forwarded is every rotation once.
  EXPECT_NE(ForwardedRotations(4, 20, 8, false, rng), ForwardedRotations(4, 20, 8, false, rng));
  std::vector<int> all = ForwardedRotations(4, 20, 20, true, rng);
  std::sort(all.begin(), all.end());
  for (int k = 0; k < 20; ++k) EXPECT_EQ(all[k], k);
}

TEST(Training, TheTurnPastItsBinIsTheFractionOfABinToTheContinuousTurn) {
  const double bin = 2 * M_PI / 20;
  EXPECT_NEAR(TurnPastBin(3.3 * bin, 20), 0.3, 1e-9);
  EXPECT_NEAR(TurnPastBin(2.55 * bin, 20), -0.45, 1e-9);
  EXPECT_NEAR(TurnPastBin(-0.2 * bin, 20), -0.2, 1e-9);
  EXPECT_NEAR(TurnPastBin(-0.2 * bin + 2 * M_PI, 20), -0.2, 1e-9);
  EXPECT_EQ(NearestRotation(-0.2 * bin, 20), 0);
  EXPECT_EQ(NearestRotation(19.8 * bin, 20), 0);
}

TEST_F(SyntheticData, NeighbourTurnsTrainAndAreRecordedAndNeedFourRotations) {
  TempDir dir("nn_neighbours");
  TrainConfig cfg = TinyConfig(data(), dir.path() / "m");
  cfg.train.nets = {"matching"};
  cfg.train.loss.neighbour_turns = true;
  cfg.train.loss.rotations_per_sample = 3;
  EXPECT_TRUE(Contains(MessageOf([&] { Train(cfg); }), "--neighbour-turns: needs --rotations-per-pair of at least 4"));
  cfg.train.loss.rotations_per_sample = 5;
  cfg.train.loss.placement_weight = 1;
  const Json model = Train(cfg).model;
  EXPECT_EQ(model["training"]["options"]["loss"]["neighbour_turns"], true);
  EXPECT_EQ(model["training"]["per_net"]["matching"]["steps"], 6);
  std::ifstream log(dir.path() / "m" / "train_log.csv");
  std::string line;
  int rows = 0;
  while (std::getline(log, line))
    if (line.rfind("matching,", 0) == 0) {
      const std::string loss = line.substr(line.find(',', 9) + 1);
      EXPECT_TRUE(std::isfinite(std::stod(loss))) << line;
      ++rows;
    }
  EXPECT_GT(rows, 0);
  // The option changes what is learned: the same run without it writes other weights.
  TrainConfig off = cfg;
  off.out = dir.path() / "off";
  off.train.loss.neighbour_turns = false;
  Train(off);
  EXPECT_NE(FileBytes(dir.path() / "m" / "matching.pt"), FileBytes(dir.path() / "off" / "matching.pt"));
  // Read back: the option survives model.json, and files without it mean off.
  Json loss = model["training"]["options"]["loss"];
  EXPECT_TRUE(LossOptionsFromJson(JsonField(loss, "model.json", "loss")).neighbour_turns);
  loss.erase("neighbour_turns");
  EXPECT_FALSE(LossOptionsFromJson(JsonField(loss, "model.json", "loss")).neighbour_turns);
}

TEST_F(SyntheticData, MinedWinnersTrainAreRecordedAndChecked) {
  TempDir dir("nn_mined");
  TrainConfig cfg = TinyConfig(data(), dir.path() / "m");
  cfg.train.nets = {"matching"};
  cfg.train.loss.mined_winners = 65;
  EXPECT_TRUE(Contains(MessageOf([&] { Train(cfg); }), "--mined-winners: must be 0 to 64, got 65"));
  cfg.train.loss.mined_winners = 2;
  cfg.train.loss.placement_anchors = 0;
  EXPECT_TRUE(Contains(MessageOf([&] { Train(cfg); }), "--mined-winners: mines at the placement anchors"));
  cfg.train.loss.placement_anchors = 2;
  cfg.train.loss.placement_weight = 0;  // the mining stands alone: no cross-entropy needed
  const Json model = Train(cfg).model;
  EXPECT_EQ(model["training"]["options"]["loss"]["mined_winners"], 2);
  // The option changes what is learned: the same run without it writes other weights.
  TrainConfig off = cfg;
  off.out = dir.path() / "off";
  off.train.loss.mined_winners = 0;
  Train(off);
  EXPECT_NE(FileBytes(dir.path() / "m" / "matching.pt"), FileBytes(dir.path() / "off" / "matching.pt"));
  // Read back: the option survives model.json, files without it mean off, a wrong value is named.
  Json loss = model["training"]["options"]["loss"];
  EXPECT_EQ(LossOptionsFromJson(JsonField(loss, "model.json", "loss")).mined_winners, 2);
  loss["mined_winners"] = -1;
  EXPECT_TRUE(Contains(MessageOf([&] { LossOptionsFromJson(JsonField(loss, "model.json", "loss")); }), "mined_winners"));
  loss.erase("mined_winners");
  EXPECT_EQ(LossOptionsFromJson(JsonField(loss, "model.json", "loss")).mined_winners, 0);
}

TEST(Training, TheCosineScheduleFallsFromTheLearningRateToZeroAndConstantStays) {
  TrainOptions o;
  o.learning_rate = 0.002;
  for (int step : {0, 7, 99}) EXPECT_DOUBLE_EQ(LearningRateAt(o, step, 100), 0.002);
  o.lr_schedule = "cosine";
  EXPECT_DOUBLE_EQ(LearningRateAt(o, 0, 100), 0.002);
  EXPECT_NEAR(LearningRateAt(o, 50, 100), 0.001, 1e-12);
  EXPECT_NEAR(LearningRateAt(o, 25, 100), 0.001 * (1 + std::sqrt(0.5)), 1e-12);
  EXPECT_NEAR(LearningRateAt(o, 100, 100), 0, 1e-12);
  for (int step = 1; step < 100; ++step) EXPECT_LT(LearningRateAt(o, step, 100), LearningRateAt(o, step - 1, 100)) << step;
  o.lr_schedule = "step";
  EXPECT_TRUE(Contains(MessageOf([&] { LearningRateAt(o, 0, 100); }), "--lr-schedule: unknown schedule \"step\" (constant, cosine)"));
}

TEST_F(SyntheticData, TheLearningRateScheduleIsAppliedRecordedAndCheckedFirst) {
  TempDir dir("nn_schedule");
  TrainConfig cfg = TinyConfig(data(), dir.path() / "cosine");
  cfg.train.nets = {"suction"};
  cfg.train.lr_schedule = "cosine";
  const Json model = Train(cfg).model;
  EXPECT_EQ(model["training"]["options"]["lr_schedule"], "cosine");
  // The schedule changes what is learned: the same run at a constant rate writes other weights.
  TrainConfig constant = cfg;
  constant.out = dir.path() / "constant";
  constant.train.lr_schedule = "constant";
  Train(constant);
  EXPECT_NE(FileBytes(dir.path() / "cosine" / "suction.pt"), FileBytes(dir.path() / "constant" / "suction.pt"));
  TrainConfig bad = cfg;
  bad.out = dir.path() / "bad";
  bad.train.lr_schedule = "linear";
  EXPECT_TRUE(Contains(MessageOf([&] { Train(bad); }), "--lr-schedule: unknown schedule"));
  EXPECT_FALSE(fs::exists(dir.path() / "bad"));
}

TEST_F(SyntheticData, AStopHookEndsOneNetworkAtACheckpointAndTheModelSaysSo) {
  // The hook `learn --minutes` gives the trainer, driven by step counts instead of a clock: the
  // place network stops at its first checkpoint (step 2 of 6), the others run all their steps.
  TempDir dir("nn_stop");
  TrainConfig cfg = TinyConfig(data(), dir.path() / "m");
  std::vector<std::pair<std::string, int>> asked;
  cfg.stop_early = [&](const std::string& net, int done) {
    asked.emplace_back(net, done);
    return net == "place";
  };
  const Json model = Train(cfg).model;
  const Json& per_net = model["training"]["per_net"];
  EXPECT_EQ(per_net["place"]["steps"], 2);
  EXPECT_EQ(per_net["place"]["stopped_early"], true);
  EXPECT_TRUE(per_net["place"]["valid"]["top1"].is_number());  // validated where it stopped
  for (const char* net : {"suction", "matching"}) {
    EXPECT_EQ(per_net[net]["steps"], 6) << net;
    EXPECT_FALSE(per_net[net].value("stopped_early", false)) << net;
  }
  // Asked at the checkpoints before the last step: suction 2 and 4, place 2, matching 2 and 4.
  const std::vector<std::pair<std::string, int>> expected = {
      {"suction", 2}, {"suction", 4}, {"place", 2}, {"matching", 2}, {"matching", 4}};
  EXPECT_EQ(asked, expected);
  EXPECT_NO_THROW(Model::Load(dir.path() / "m"));
}

TEST_F(SyntheticData, ResumeWithOtherOptionsNamesTheCheckpointField) {
  TempDir dir("nn_resume_opts");
  TrainConfig killed = TinyConfig(data(), dir.path() / "m");
  killed.abort_after_steps = 3;
  EXPECT_THROW(Train(killed), TrainingAborted);
  TrainConfig other = TinyConfig(data(), dir.path() / "m");
  other.resume = true;
  other.network.base_channels = 8;
  EXPECT_EQ(MessageOf([&] { Train(other); }), (dir.path() / "m" / "checkpoint" / "state.json").string() +
                                                  ": network: differs from this run's network options (profile and sizes)");
}

// A diverging run stops at the first step whose loss or gradients are not finite, names the network
// and the step, and leaves the last checkpoint with finite weights, from which it resumes.
TEST_F(SyntheticData, ANonFiniteLossStopsTrainingAndKeepsTheLastCheckpoint) {
  TempDir dir("nn_nan");
  TrainConfig cfg = TinyConfig(data(), dir.path() / "m");
  cfg.train.nets = {"suction"};
  cfg.train.learning_rate = 1e30;  // the first applied step sends the weights past float's range
  cfg.train.checkpoint_every = 1;
  const std::string message = MessageOf([&] { Train(cfg); });
  EXPECT_TRUE(Contains(message, (dir.path() / "m").string() + ": training stopped at suction step 2: the loss or a gradient is not finite"))
      << message;
  EXPECT_TRUE(Contains(message, "the checkpoint of step 1 is kept; lower --learning-rate")) << message;
  EXPECT_FALSE(fs::exists(dir.path() / "m" / "model.json"));
  // The checkpoint is whole: a resume reads it and meets the same step again.
  cfg.resume = true;
  EXPECT_EQ(MessageOf([&] { Train(cfg); }), message);
}

// --balance-kits: a dataset of 3 samples beside one of 30 is drawn half the time, not 3 in 33;
// without it a draw is one uniform pick over all samples, as before the option existed.
TEST(DrawSample, BalancedDrawsEachDatasetAsOftenWhateverItsSize) {
  std::vector<MapSample> samples(33);
  for (size_t i = 0; i < samples.size(); ++i) samples[i].source = i < 30 ? 0 : 1;
  std::vector<const MapSample*> train;
  for (const auto& s : samples) train.push_back(&s);
  for (const bool balance : {true, false}) {
    Rng rng = MakeRng(3, balance);
    int small = 0;
    const int draws = 4000;
    for (int i = 0; i < draws; ++i) small += DrawSample(train, balance, rng).source == 1;
    EXPECT_NEAR(double(small) / draws, balance ? 0.5 : 3.0 / 33, 0.03) << balance;
  }
  Rng a = MakeRng(9, 0), b = MakeRng(9, 0);
  EXPECT_EQ(&DrawSample(train, false, a), train[UniformInt(b, 0, 32)]);
}

// Train's typed result is what model.json's "training" says, network by network.
TEST(TrainResult, ReadsEveryNetworkOfAModelJsonAndNamesAMissingField) {
  const Json model = {
      {"training",
       {{"seconds", 12.5},
        {"per_net",
         {{"matching", {{"steps", 400}, {"seconds", 10.0}, {"images_per_s", 3.5}, {"valid", {{"top1", 0.5}}}, {"stopped_early", true}}},
          {"suction", {{"steps", 100}, {"seconds", 0.0}, {"from_init", "models/fruits"}}}}}}}};
  const TrainResult r = TrainResult::FromModelJson(model, "m/model.json");
  EXPECT_DOUBLE_EQ(r.seconds, 12.5);
  ASSERT_EQ(r.nets.size(), 2u);
  EXPECT_EQ(r.nets[0].net, "matching");
  EXPECT_EQ(r.nets[0].steps, 400);
  EXPECT_TRUE(r.nets[0].stopped_early);
  EXPECT_EQ(r.nets[0].valid.at("top1"), 0.5);
  EXPECT_EQ(r.nets[1].from_init, "models/fruits");
  EXPECT_EQ(r.nets[1].images_per_s, 0.0);
  EXPECT_EQ(r.model, model);
  EXPECT_TRUE(Contains(MessageOf([] { TrainResult::FromModelJson(Json::object(), "m/model.json"); }), "m/model.json: training"));
}

TEST(ModelFiles, MissingOrMalformedFilesAreNamed) {
  TempDir dir("nn_model_files");
  EXPECT_EQ(MessageOf([&] { Model::Load(dir.path()); }),
            (dir.path() / "model.json").string() + ": no such file (is " + dir.path().string() + " a model directory?)");
  Json j = {{"format", "form2fit-model"},
            {"version", kModelVersion},
            {"network", ToJson(Tiny())},
            {"normalisation", ToJson(Normalisation{})},
            {"nets", {"suction"}}};
  j["network"]["downsample"] = 0;
  WriteJsonFile(dir.path() / "model.json", j);
  EXPECT_EQ(MessageOf([&] { Model::Load(dir.path()); }), (dir.path() / "model.json").string() + ": network.downsample: must be 1 to 8");
  j["network"]["downsample"] = 2;
  WriteJsonFile(dir.path() / "model.json", j);
  EXPECT_EQ(MessageOf([&] { Model::Load(dir.path()); }),
            (dir.path() / "suction.pt").string() + ": cannot read network weights: no such file");
  std::ofstream(dir.path() / "suction.pt") << "not a torch archive";
  EXPECT_EQ(MessageOf([&] { Model::Load(dir.path()); }).rfind((dir.path() / "suction.pt").string() + ": cannot read network weights: ", 0),
            0u);
  // Weights of another size do not load silently.
  NetworkOptions wide = Tiny();
  wide.base_channels = 8;
  Fcn other = MakeMapNetwork(wide);
  SaveNetwork(other, dir.path() / "suction.pt");
  EXPECT_EQ(MessageOf([&] { Model::Load(dir.path()); }).rfind((dir.path() / "suction.pt").string() + ": cannot read network weights: ", 0),
            0u);
}

TEST(ModelFiles, AShippedModelLoadsByItsNameAndAFolderAlwaysWins) {
  EXPECT_EQ(ResolveModelDir("tape-runner"), DataDir() / "models" / "tape-runner");
  EXPECT_EQ(Model::Load("tape-runner").info().nets.size(), 3u);
  // A folder of that name in the working directory is what the user meant; paths are never
  // looked up in the data folder; unknown names come back for the loader's own message.
  const TempDir dir("resolve_model");
  EXPECT_EQ(ResolveModelDir(dir.path()), dir.path());
  EXPECT_EQ(ResolveModelDir("sub/tape-runner"), std::filesystem::path("sub/tape-runner"));
  EXPECT_EQ(ResolveModelDir("no-such-model"), std::filesystem::path("no-such-model"));
  EXPECT_EQ(MessageOf([&] { Model::Load("no-such-model"); }),
            "no-such-model/model.json: no such file (is no-such-model a model directory?)");
}

TEST(ModelFiles, CudaWithoutAGpuIsAClearError) {
  if (torch::cuda::is_available()) GTEST_SKIP() << "a GPU is visible";
  TrainConfig c;
  c.train.device = "cuda";
  EXPECT_NE(MessageOf([&] { Train(c); }).find("--device: cuda:"), std::string::npos);
}

}  // namespace
}  // namespace form2fit::nn
