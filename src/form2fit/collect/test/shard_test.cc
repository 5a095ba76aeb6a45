// Sharded collection (`collect --shard I/N`) and `data merge` (data/dataset_merge.h): the shards
// of N machines joined equal the one-machine dataset byte for byte; shards that do not belong
// together are refused with the field that differs.

#include <gtest/gtest.h>

#include "form2fit/collect/collector.h"
#include "form2fit/collect/test/collect_test_util.h"
#include "form2fit/common/error.h"
#include "form2fit/common/json.h"
#include "form2fit/data/dataset_merge.h"
#include "form2fit/data/dataset_reader.h"

namespace form2fit::collect {
namespace {

namespace fs = std::filesystem;

using testing::Bytes;
fs::path ShardDir(const std::string& name) { return testing::FreshDir("shard", name); }

CollectorOptions Options(int shard_index, int shard_count, uint64_t seed = 5) {
  CollectorOptions opt;
  opt.sequences = 5;
  opt.seed = seed;
  opt.shard_index = shard_index;
  opt.shard_count = shard_count;
  return opt;
}

const kits::KitModel& TapeRunner() {
  static const kits::KitModel kit = kits::LoadKit(kits::ResolveKit("tape-runner"));
  return kit;
}

/// Shard I of 2 of the test's collection (collected once per process).
const fs::path& Shard(int index) {
  static const std::vector<fs::path> dirs = [] {
    std::vector<fs::path> out;
    for (int i = 0; i < 2; ++i) {
      out.push_back(ShardDir("s" + std::to_string(i)));
      Collect(TapeRunner(), out.back(), Options(i, 2));
    }
    return out;
  }();
  return dirs.at(index);
}

std::string MessageOf(const std::function<void()>& f) {
  try {
    f();
  } catch (const InputError& e) {
    return e.what();
  }
  return "(no error)";
}

TEST(Shard, AShardHoldsItsOwnSequencesAndSaysSo) {
  const Json m = ReadJsonFile(Shard(1) / "manifest.json");
  EXPECT_EQ(m.at("shard"), (Json{{"index", 1}, {"count", 2}}));
  EXPECT_EQ(m.at("sequences_requested"), 5);
  std::vector<int> ids;
  for (const auto& s : m.at("sequences")) ids.push_back(s.at("id"));
  EXPECT_EQ(ids, (std::vector<int>{1, 3}));
  EXPECT_EQ(data::DatasetReader(Shard(1)).Steps().size(), 2u) << "a shard reads as a dataset of its sequences";
}

TEST(Shard, MergedShardsEqualTheOneMachineDatasetByteForByte) {
  const fs::path whole = ShardDir("whole"), merged = ShardDir("merged");
  Collect(TapeRunner(), whole, Options(0, 1));
  const data::MergeResult r = data::MergeShards({Shard(1), Shard(0)}, merged);  // any order
  EXPECT_EQ(r.shards, 2);
  EXPECT_EQ(r.sequences, 5);
  EXPECT_EQ(r.steps, 5);
  std::vector<fs::path> files;
  for (const auto& e : fs::recursive_directory_iterator(whole))
    if (e.is_regular_file()) files.push_back(fs::relative(e.path(), whole));
  size_t merged_files = 0;
  for (const auto& e : fs::recursive_directory_iterator(merged)) merged_files += e.is_regular_file();
  ASSERT_GT(files.size(), 20u);
  EXPECT_EQ(files.size(), merged_files);
  for (const auto& f : files) EXPECT_EQ(Bytes(whole / f), Bytes(merged / f)) << f;  // manifest.json included
  EXPECT_FALSE(fs::exists(fs::path(merged.string() + ".tmp")));
}

TEST(Shard, MergeRefusesShardsThatDoNotBelongTogether) {
  // Another seed's shard 1.
  const fs::path other_seed = ShardDir("seed9");
  Collect(TapeRunner(), other_seed, Options(1, 2, 9));
  EXPECT_NE(MessageOf([&] {
              data::MergeShards({Shard(0), other_seed}, ShardDir("m1"));
            }).find(other_seed.string() + "/manifest.json: seed: is 9"),
            std::string::npos);
  // Another kit's.
  const fs::path other_kit = ShardDir("floss");
  CollectorOptions floss = Options(1, 2);
  Collect(kits::LoadKit(kits::ResolveKit("black-floss")), other_kit, floss);
  EXPECT_NE(MessageOf([&] {
              data::MergeShards({Shard(0), other_kit}, ShardDir("m2"));
            }).find("kit: is \"black-floss\""),
            std::string::npos);
  // A gap, a repeat, a whole dataset, an existing output.
  EXPECT_NE(MessageOf([&] { data::MergeShards({Shard(0)}, ShardDir("m3")); }).find("shard 1/2 is missing"), std::string::npos);
  EXPECT_NE(MessageOf([&] { data::MergeShards({Shard(0), Shard(0)}, ShardDir("m4")); }).find("shard 0/2 given twice"), std::string::npos);
  const fs::path whole = ShardDir("whole2");
  Collect(TapeRunner(), whole, Options(0, 1));
  EXPECT_NE(MessageOf([&] { data::MergeShards({whole}, ShardDir("m5")); }).find("not a shard"), std::string::npos);
  EXPECT_NE(MessageOf([&] { data::MergeShards({Shard(0), Shard(1)}, whole); }).find("already exists"), std::string::npos);
  for (const char* m : {"m1", "m2", "m3", "m4", "m5"}) EXPECT_FALSE(fs::exists(ShardDir(m))) << m << ": a refused merge writes nothing";
}

TEST(Shard, MergeRefusesAnUnfinishedOrIncompleteShard) {
  // A shard killed in its second sequence.
  const fs::path killed = ShardDir("killed");
  CollectorOptions opt = Options(1, 2);
  opt.abort_after_steps = 1;
  EXPECT_THROW(Collect(TapeRunner(), killed, opt), std::runtime_error);
  const std::string message = MessageOf([&] { data::MergeShards({Shard(0), killed}, ShardDir("m6")); });
  EXPECT_NE(message.find("sequence 3 of shard 1/2 is missing"), std::string::npos) << message;
  // Resumed, it merges.
  opt.abort_after_steps = -1;
  opt.resume = true;
  Collect(TapeRunner(), killed, opt);
  EXPECT_EQ(data::MergeShards({Shard(0), killed}, ShardDir("m7")).sequences, 5);
  // Resuming a shard as another shard is refused.
  CollectorOptions wrong = Options(0, 2);
  wrong.resume = true;
  EXPECT_NE(MessageOf([&] { Collect(TapeRunner(), killed, wrong); }).find("shard: is"), std::string::npos);
}

TEST(Shard, BadShardsAreRefused) {
  EXPECT_EQ(ParseShard("1/4"), std::make_pair(1, 4));
  for (const char* bad : {"4/4", "-1/2", "1/0", "1", "a/b", "1/2x", ""})
    EXPECT_NE(MessageOf([&] { ParseShard(bad); }).find("--shard"), std::string::npos) << bad;
  EXPECT_NE(MessageOf([&] { Collect(TapeRunner(), ShardDir("many"), Options(0, 6)); }).find("would leave some empty"), std::string::npos);
}

}  // namespace
}  // namespace form2fit::collect
