#pragma once
/// How many threads inference uses, and a loop that spreads its iterations over them.

#include <exception>
#include <functional>

namespace form2fit {

/// The threads one process may use for inference: OMP_NUM_THREADS when it is a positive number
/// (scripts/paper_tables.sh divides the cores between its parallel runs that way), else every
/// core the calling thread may run on (its affinity: taskset, a container's cpuset). libtorch's
/// intra-op threads (nn/model.h SetThreads) and the planner's search over rotations use it.
int InferenceThreads();

/// Calls body(i) for every i in [0, n), iterations i, i + t, i + 2t, ... on thread i (t threads
/// at most, fewer when n is smaller; t <= 1 runs them all on the calling thread, in order). Each
/// iteration must write only its own results. The first exception an iteration throws (in the
/// lowest thread) is rethrown after every thread has finished.
void ParallelFor(int n, int threads, const std::function<void(int)>& body);

}  // namespace form2fit
