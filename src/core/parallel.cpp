#include "mvr/core/parallel.h"

#include <atomic>
#include <map>
#include <memory>
#include <mutex>
#include <thread>

#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>
#include <tbb/task_arena.h>

#include "mvr/core/logging.h"

namespace mvr {

namespace {

// One arena per thread count, created once: building an arena per call costs time and lets the
// calling thread run a short loop alone before any worker has joined.
tbb::task_arena& ArenaFor(int threads) {
  static std::mutex mutex;
  static std::map<int, std::unique_ptr<tbb::task_arena>> arenas;
  std::lock_guard<std::mutex> lock(mutex);
  auto& arena = arenas[threads];
  if (!arena) arena = std::make_unique<tbb::task_arena>(threads);
  return *arena;
}

}  // namespace

int ResolveNumThreads(int num_threads) {
  const unsigned hw = std::thread::hardware_concurrency();
  const int all = hw > 0 ? static_cast<int>(hw) : 1;
  if (num_threads <= 0) return all;
  if (num_threads > all) {
    // More threads than the machine runs gain nothing (TBB's worker pool is that size anyway),
    // and an arena of 100000 slots ended the process in SIGSEGV at exit. Said once per process.
    static std::atomic<bool> warned{false};
    if (!warned.exchange(true)) {
      LogWarning("{} threads asked for; capped to the {} this machine runs", num_threads, all);
    }
    return all;
  }
  return num_threads;
}

void ParallelFor(int64_t begin, int64_t end, const std::function<void(int64_t)>& fn,
                 int num_threads) {
  if (end <= begin) return;
  const int threads = ResolveNumThreads(num_threads);
  if (threads == 1 || end - begin == 1) {
    for (int64_t i = begin; i < end; ++i) fn(i);
    return;
  }
  ArenaFor(threads).execute([&] {
    tbb::parallel_for(
        tbb::blocked_range<int64_t>(begin, end, 1),
        [&](const tbb::blocked_range<int64_t>& r) {
          for (int64_t i = r.begin(); i < r.end(); ++i) fn(i);
        },
        tbb::simple_partitioner());
  });
}

void ParallelForRange(int64_t begin, int64_t end, int64_t grain,
                      const std::function<void(int64_t, int64_t)>& fn, int num_threads) {
  if (end <= begin) return;
  const int threads = ResolveNumThreads(num_threads);
  if (grain < 1) grain = 1;
  if (threads == 1 || end - begin <= grain) {
    fn(begin, end);
    return;
  }
  ArenaFor(threads).execute([&] {
    tbb::parallel_for(
        tbb::blocked_range<int64_t>(begin, end, grain),
        [&](const tbb::blocked_range<int64_t>& r) { fn(r.begin(), r.end()); },
        tbb::simple_partitioner());
  });
}

}  // namespace mvr
