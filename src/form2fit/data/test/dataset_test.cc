#include "form2fit/data/dataset.h"

#include <algorithm>
#include <cmath>

#include <gtest/gtest.h>

#include "form2fit/common/error.h"
#include "form2fit/data/test/test_datasets.h"

namespace form2fit::data {
namespace {

using namespace testing;  // NOLINT(build/namespaces): the shared test dataset
using perception::testing::Contains;
using perception::testing::MessageOf;
using perception::testing::TempDir;

TEST(Dataset, SplitsAreDeterministicFromTheSequenceId) {
  EXPECT_EQ(SplitOf(0), Split::kTrain);
  EXPECT_EQ(SplitOf(7), Split::kTrain);
  EXPECT_EQ(SplitOf(8), Split::kValid);
  EXPECT_EQ(SplitOf(9), Split::kTest);
  EXPECT_EQ(SplitOf(118), Split::kValid);
  int counts[3] = {0, 0, 0};
  for (int id = 0; id < 1000; ++id) ++counts[int(SplitOf(id))];
  EXPECT_EQ(counts[0], 800);
  EXPECT_EQ(counts[1], 100);
  EXPECT_EQ(counts[2], 100);
  EXPECT_EQ(SplitName(Split::kValid), "valid");
}

}  // namespace
}  // namespace form2fit::data
