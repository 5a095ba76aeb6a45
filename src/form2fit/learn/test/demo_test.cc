#include "form2fit/learn/demo.h"

#include <gtest/gtest.h>

#include "form2fit/common/error.h"
#include "form2fit/nn/options.h"

namespace form2fit::learn {
namespace {

// With a shipped model the demo fine-tunes it on a little data; from scratch it collects more and
// trains the profile's steps; the seeds of collection, training and trials differ.
TEST(Demo, FineTunesTheShippedModelUnlessToldOtherwise) {
  const kits::KitModel fruits = kits::LoadKits("fruits").at(0);
  DemoOptions o;
  o.trials = 12;
  o.seed = 5;
  const DemoSetup tune = PlanDemo(fruits, o);
  EXPECT_TRUE(tune.fine_tune);
  EXPECT_EQ(tune.training.init, tune.shipped);
  EXPECT_EQ(tune.shipped.filename(), "fruits");
  EXPECT_EQ(tune.collection.sequences, kFineTuneSequences);
  EXPECT_EQ(tune.training.train.steps, kFineTuneSteps);
  EXPECT_DOUBLE_EQ(tune.training.train.learning_rate, kFineTuneLearningRate);
  EXPECT_EQ(tune.collection.seed, 5u);
  EXPECT_EQ(tune.training.train.seed, 6u);
  EXPECT_EQ(tune.trials.seed, 7u);
  EXPECT_EQ(tune.trials.trials_per_kit_pose, 3);
  EXPECT_EQ(tune.training.data.at(0), o.out / "data");

  o.from_scratch = true;
  o.steps = 7;
  const DemoSetup scratch = PlanDemo(fruits, o);
  EXPECT_FALSE(scratch.fine_tune);
  EXPECT_TRUE(scratch.training.init.empty());
  EXPECT_EQ(scratch.collection.sequences, kScratchSequences);
  EXPECT_EQ(scratch.training.train.steps, 7);
  EXPECT_DOUBLE_EQ(scratch.training.train.learning_rate, nn::ProfileTrainOptions("cpu").learning_rate);
}

// Another grid: only from scratch (the shipped model knows 2 mm cells), and then everywhere.
TEST(Demo, AnotherGridNeedsFromScratchAndReachesEveryStage) {
  const kits::KitModel fruits = kits::LoadKits("fruits").at(0);
  DemoOptions o;
  o.workspace = geometry::WorkspaceAtPixelSize(0.003);
  EXPECT_THROW(PlanDemo(fruits, o), InputError);
  o.from_scratch = true;
  const DemoSetup s = PlanDemo(fruits, o);
  EXPECT_TRUE(geometry::SameGrid(s.collection.workspace, *o.workspace));
  EXPECT_TRUE(geometry::SameGrid(s.trials.workspace, *o.workspace));
  EXPECT_TRUE(geometry::SameGrid(s.workspace, *o.workspace));
}

}  // namespace
}  // namespace form2fit::learn
