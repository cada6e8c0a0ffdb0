#pragma once

#include <chrono>

namespace mvr {

// Wall-clock stopwatch.
class Timer {
 public:
  Timer() : start_(Clock::now()) {}
  void Restart() { start_ = Clock::now(); }
  double ElapsedSeconds() const {
    return std::chrono::duration<double>(Clock::now() - start_).count();
  }
  double ElapsedMs() const { return 1e3 * ElapsedSeconds(); }

 private:
  using Clock = std::chrono::steady_clock;
  Clock::time_point start_;
};

// Peak resident set size of this process in bytes since the start or the last ResetPeakMemory()
// (0 where unknown).
size_t PeakMemoryBytes();
// Starts a new peak measurement (Linux: /proc/self/clear_refs); no-op where unsupported.
void ResetPeakMemory();

}  // namespace mvr
