#include "form2fit/common/memory.h"

#include <gtest/gtest.h>

#if defined(__SANITIZE_ADDRESS__)
#define FORM2FIT_ASAN 1
#elif defined(__has_feature)
#if __has_feature(address_sanitizer)
#define FORM2FIT_ASAN 1
#endif
#endif

namespace form2fit {
namespace {

TEST(Memory, GlibcAcceptsTheAllocatorSettings) {
#ifdef FORM2FIT_ASAN
  GTEST_SKIP() << "AddressSanitizer replaces glibc's allocator (its mallopt accepts nothing)";
#endif
  // A threshold above glibc's maximum (or a negative one) would be refused and leave the default
  // mmap-per-large-block behaviour in place without a word.
  EXPECT_TRUE(KeepFreedMemoryForReuse());
}

}  // namespace
}  // namespace form2fit
