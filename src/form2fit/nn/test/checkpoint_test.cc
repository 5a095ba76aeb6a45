#include "form2fit/nn/checkpoint.h"

#include <cmath>

#include <gtest/gtest.h>

#include "form2fit/common/error.h"
#include "form2fit/perception/test/test_util.h"

namespace form2fit::nn {
namespace {

using perception::testing::Contains;
using perception::testing::MessageOf;

CheckpointState InProgress() {
  CheckpointState s;
  s.network = {{"profile", "cpu"}};
  s.train = {{"steps", 400}};
  s.data = {"d_fruits", "d_zoo"};
  s.init = "models/fruits";
  s.normalisation = {{"height_mean", 0.01}};
  s.finished = {{"suction", {{"steps", 400}, {"seconds", 12.5}}}};
  s.log = {{"suction", 40, 0.25, 1.5, {{"top1", 0.5}}}, {"place", 40, 0.125, 2.0, Json::object()}};
  s.current = "place";
  s.step = 50;
  s.weights = "place_step000050.pt";
  s.optimizer = "place_step000050_optimizer.pt";
  s.seconds = 3.25;
  return s;
}

// What state.json holds reads back field for field, between networks as in the middle of one.
TEST(Checkpoint, StateRoundTripsThroughItsJson) {
  for (bool between : {false, true}) {
    CheckpointState s = InProgress();
    if (between) s.current.reset(), s.weights.reset(), s.optimizer.reset(), s.step = 0;
    const Json j = s.ToJson();
    EXPECT_EQ(j.at("format"), kCheckpointFormat);
    EXPECT_EQ(j.at("current").is_null(), between);
    const CheckpointState back = CheckpointState::FromJson(j, "m/checkpoint/state.json");
    EXPECT_EQ(back.ToJson(), j);
    EXPECT_EQ(back.current, s.current);
    EXPECT_EQ(back.weights, s.weights);
    ASSERT_EQ(back.log.size(), 2u);
    EXPECT_EQ(back.log[1].net, "place");
    EXPECT_EQ(back.log[0].valid.at("top1"), 0.5);
  }
}

TEST(Checkpoint, AnotherFormatOrANetworkInProgressWithoutItsFilesIsNamed) {
  Json j = InProgress().ToJson();
  j["format"] = "something-else";
  EXPECT_TRUE(Contains(MessageOf([&] { CheckpointState::FromJson(j, "m/state.json"); }), "m/state.json: format: is not"));
  j = InProgress().ToJson();
  j["weights"] = nullptr;
  EXPECT_TRUE(Contains(MessageOf([&] { CheckpointState::FromJson(j, "m/state.json"); }), "m/state.json: weights: names no file"));
  j = InProgress().ToJson();
  j.erase("log");
  EXPECT_TRUE(Contains(MessageOf([&] { CheckpointState::FromJson(j, "m/state.json"); }), "m/state.json: log"));
  // A loss that was not finite was written as null and reads back as NaN.
  j = InProgress().ToJson();
  j["log"][0]["train_loss"] = nullptr;
  EXPECT_TRUE(std::isnan(CheckpointState::FromJson(j, "m/state.json").log[0].train_loss));
}

}  // namespace
}  // namespace form2fit::nn
