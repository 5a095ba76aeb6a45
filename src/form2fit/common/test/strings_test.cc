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

TEST(PrintableText, WritesEveryByteOutsidePrintableAsciiAsAnEscape) {
  EXPECT_EQ(PrintableText("last read: '2\xff\n'"), "last read: '2\\xff\\x0a'");
  EXPECT_EQ(PrintableText("caf\xc3\xa9"), "caf\\xc3\\xa9");
  EXPECT_EQ(PrintableText("plain [1, 2]"), "plain [1, 2]");
}

}  // namespace
}  // namespace form2fit
