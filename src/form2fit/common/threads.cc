#include "form2fit/common/threads.h"

#include <sched.h>

#include <algorithm>
#include <cstdlib>
#include <thread>
#include <vector>

namespace form2fit {

int InferenceThreads() {
  const char* env = std::getenv("OMP_NUM_THREADS");
  const int from_env = env ? std::atoi(env) : 0;
  if (from_env > 0) return from_env;
  // The cores this thread may run on (taskset, a container's cpuset), which
  // hardware_concurrency ignores.
  cpu_set_t allowed;
  if (sched_getaffinity(0, sizeof(allowed), &allowed) == 0 && CPU_COUNT(&allowed) > 0) return CPU_COUNT(&allowed);
  return static_cast<int>(std::max(1u, std::thread::hardware_concurrency()));
}

void ParallelFor(int n, int threads, const std::function<void(int)>& body) {
  const int t = std::min(threads, n);
  if (t <= 1) {
    for (int i = 0; i < n; ++i) body(i);
    return;
  }
  std::vector<std::exception_ptr> errors(static_cast<size_t>(t));
  auto run = [&](int first) {
    try {
      for (int i = first; i < n; i += t) body(i);
    } catch (...) {
      errors[static_cast<size_t>(first)] = std::current_exception();
    }
  };
  std::vector<std::thread> workers;
  for (int first = 1; first < t; ++first) workers.emplace_back(run, first);
  run(0);
  for (std::thread& w : workers) w.join();
  for (const std::exception_ptr& e : errors)
    if (e) std::rethrow_exception(e);
}

}  // namespace form2fit
