#include "form2fit/common/strings.h"

#include <gtest/gtest.h>

namespace form2fit {
namespace {

TEST(SplitCommaList, KeepsOrderAndEmptyItems) {
  EXPECT_EQ(SplitCommaList("tape-runner,tape-runner,black-floss"),
            (std::vector<std::string>{"tape-runner", "tape-runner", "black-floss"}));
  EXPECT_EQ(SplitCommaList("a,,b"), (std::vector<std::string>{"a", "", "b"}));
  EXPECT_EQ(SplitCommaList(""), (std::vector<std::string>{""}));
  EXPECT_EQ(SplitCommaList("a,"), (std::vector<std::string>{"a", ""}));
}

}  // namespace
}  // namespace form2fit
