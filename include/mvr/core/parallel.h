// Threads across independent items (images, pairs, rows). Backed by TBB inside parallel.cpp;
// callers only see these functions. An exception thrown by one item stops the loop and is
// rethrown to the caller.
#pragma once

#include <cstdint>
#include <functional>

namespace mvr {

// num_threads <= 0 means all hardware threads; more than the hardware runs are capped to that
// (with a warning, once per process).
int ResolveNumThreads(int num_threads);

// Calls fn(i) for every i in [begin, end), on up to num_threads threads, one item per task
// (for coarse items: an image, a pair).
void ParallelFor(int64_t begin, int64_t end, const std::function<void(int64_t)>& fn,
                 int num_threads = -1);

// Calls fn(b, e) on sub-ranges of [begin, end) of about `grain` items (for fine items: rows).
void ParallelForRange(int64_t begin, int64_t end, int64_t grain,
                      const std::function<void(int64_t, int64_t)>& fn, int num_threads = -1);

}  // namespace mvr
