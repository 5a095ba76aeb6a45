#include "form2fit/common/threads.h"

#include <sched.h>

#include <atomic>
#include <cstdlib>
#include <stdexcept>
#include <thread>
#include <vector>

#include <gtest/gtest.h>

namespace form2fit {
namespace {

TEST(ParallelFor, CallsEveryIterationOnceOnAsManyThreadsAsAsked) {
  for (const int threads : {0, 1, 2, 5, 40}) {
    std::vector<int> calls(17, 0);
    std::vector<std::thread::id> by(17);
    ParallelFor(17, threads, [&](int i) {
      ++calls[static_cast<size_t>(i)];
      by[static_cast<size_t>(i)] = std::this_thread::get_id();
    });
    for (const int c : calls) EXPECT_EQ(c, 1) << threads << " threads";
    // Iteration i runs on thread i mod t; thread 0 is the caller.
    EXPECT_EQ(by[0], std::this_thread::get_id());
    if (threads >= 2) {
      EXPECT_NE(by[1], by[0]) << threads << " threads";
      if (threads < 17) {
        EXPECT_EQ(by[static_cast<size_t>(threads)], by[0]) << threads << " threads";
      }
    }
  }
  int none = 0;
  ParallelFor(0, 4, [&](int) { ++none; });
  EXPECT_EQ(none, 0);
}

TEST(ParallelFor, RethrowsAnIterationsErrorAfterTheOthersFinish) {
  std::atomic<int> done{0};
  EXPECT_THROW(ParallelFor(9, 3,
                           [&](int i) {
                             if (i == 4) throw std::runtime_error("iteration 4");
                             ++done;
                           }),
               std::runtime_error);
  // Thread 1 (iterations 1, 4, 7) stops at 4; the other threads run all of theirs.
  EXPECT_EQ(done.load(), 7);
}

TEST(InferenceThreads, FollowsOmpNumThreadsElseTheCoresThisThreadMayUse) {
  const char* saved = std::getenv("OMP_NUM_THREADS");
  const std::string old = saved ? saved : "";
  cpu_set_t allowed;
  ASSERT_EQ(sched_getaffinity(0, sizeof(allowed), &allowed), 0);
  setenv("OMP_NUM_THREADS", "3", 1);
  EXPECT_EQ(InferenceThreads(), 3);
  setenv("OMP_NUM_THREADS", "zero", 1);
  EXPECT_EQ(InferenceThreads(), CPU_COUNT(&allowed));
  unsetenv("OMP_NUM_THREADS");
  EXPECT_EQ(InferenceThreads(), CPU_COUNT(&allowed));
  // Pinned to one core (as `taskset -c` would), one thread.
  int first = 0;
  while (!CPU_ISSET(first, &allowed)) ++first;
  cpu_set_t one;
  CPU_ZERO(&one);
  CPU_SET(first, &one);
  ASSERT_EQ(sched_setaffinity(0, sizeof(one), &one), 0);
  EXPECT_EQ(InferenceThreads(), 1);
  ASSERT_EQ(sched_setaffinity(0, sizeof(allowed), &allowed), 0);
  if (saved) setenv("OMP_NUM_THREADS", old.c_str(), 1);
}

}  // namespace
}  // namespace form2fit
