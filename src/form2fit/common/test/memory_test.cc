#include "form2fit/common/memory.h"

#include <gtest/gtest.h>

namespace form2fit {
namespace {

TEST(Memory, GlibcAcceptsTheAllocatorSettings) {
  // A threshold above glibc's maximum (or a negative one) would be refused and leave the default
  // mmap-per-large-block behaviour in place without a word.
  EXPECT_TRUE(KeepFreedMemoryForReuse());
}

}  // namespace
}  // namespace form2fit
