#include "form2fit/data/dataset_writer.h"

#include <algorithm>
#include <cmath>

#include <gtest/gtest.h>

#include "form2fit/common/error.h"
#include "form2fit/data/dataset_reader.h"
#include "form2fit/data/test/test_datasets.h"

namespace form2fit::data {
namespace {

using namespace testing;  // NOLINT(build/namespaces): the shared test dataset
using perception::testing::Contains;
using perception::testing::MessageOf;
using perception::testing::TempDir;

TEST(Dataset, ResumeAfterAKillSeesCompleteStepsDropsTheStepInFlightAndMakesTheSameDataset) {
  TempDir tmp("dataset");
  const fs::path whole = tmp.path() / "whole", killed = tmp.path() / "killed";
  WriteDataset(whole);
  const geometry::Workspace ws;
  const auto seqs = AllSequences(ws);
  {
    DatasetWriter writer(killed, Info(), false);
    for (int k = 0; k < 2; ++k) writer.WriteStep(0, k, seqs[0][k]);
    Finish(writer, 0);
    writer.WriteStep(1, 0, seqs[1][0]);
  }
  // Killed while writing sequence 1 step 1: a half-written step folder and a half-written manifest.
  const fs::path in_flight = killed / "seq_000001" / "step_01.tmp";
  fs::create_directories(in_flight);
  fs::copy_file(killed / "seq_000001" / "step_00" / "before_gray.png", in_flight / "before_gray.png");
  WriteBytes(killed / "manifest.json.tmp", "{\"form");

  DatasetWriter writer(killed, Info(), true);
  EXPECT_FALSE(fs::exists(in_flight));
  EXPECT_FALSE(fs::exists(killed / "manifest.json.tmp"));
  EXPECT_EQ(writer.CompletedSteps(0), 2);
  EXPECT_TRUE(writer.SequenceComplete(0));
  EXPECT_EQ(writer.CompletedSteps(1), 1);
  EXPECT_FALSE(writer.SequenceComplete(1));
  EXPECT_EQ(writer.CompletedSteps(5), 0);
  writer.WriteStep(1, 1, seqs[1][1]);
  Finish(writer, 1);

  const auto a = Tree(whole), b = Tree(killed);
  ASSERT_EQ(a.size(), b.size());
  for (const auto& [path, bytes] : a) {
    ASSERT_TRUE(b.count(path)) << path;
    EXPECT_TRUE(b.at(path) == bytes) << path << " differs";
  }
}

TEST(Dataset, AStepCountsOnlyWhenItsStepJsonParses) {
  TempDir tmp("dataset");
  const fs::path dir = tmp.path() / "ds";
  WriteDataset(dir);
  WriteBytes(dir / "seq_000001" / "step_01" / "step.json", "{\"seq");
  const DatasetWriter writer(dir, Info(), true);
  EXPECT_EQ(writer.CompletedSteps(1), 1);
  EXPECT_EQ(writer.CompletedSteps(0), 2);
}

TEST(Dataset, ResumeWithAnotherKitOrSeedNamesTheManifestField) {
  TempDir tmp("dataset");
  const fs::path dir = tmp.path() / "ds";
  WriteDataset(dir);
  DatasetInfo other = Info();
  other.kit = "fruits";
  EXPECT_EQ(MessageOf([&] { DatasetWriter(dir, other, true); }),
            (dir / "manifest.json").string() + ": kit: is \"test_kit\", resuming with \"fruits\"");
  other = Info();
  other.seed = 8;
  EXPECT_EQ(MessageOf([&] { DatasetWriter(dir, other, true); }), (dir / "manifest.json").string() + ": seed: is 7, resuming with 8");
}

TEST(Dataset, FreshWriterOnAnExistingDatasetThrowsWithThePath) {
  TempDir tmp("dataset");
  const fs::path dir = tmp.path() / "ds";
  WriteDataset(dir);
  EXPECT_EQ(MessageOf([&] { DatasetWriter(dir, Info(), false); }), dir.string() + ": already holds a dataset; use --resume or another --out");
}

}  // namespace
}  // namespace form2fit::data
