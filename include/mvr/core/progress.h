// Progress of a long loop on stderr: a bar redrawn in place on a terminal, plain lines otherwise
// (every 10% or every 5 s, whichever comes first), nothing at log level kError (-q).
// Thread-safe: workers call Advance() concurrently.
#pragma once

#include <atomic>
#include <cstddef>
#include <mutex>
#include <string>

#include "mvr/core/timer.h"

namespace mvr {

class Progress {
 public:
  Progress(std::string label, size_t total);
  ~Progress();  // finishes the display (as Done()) if still running
  Progress(const Progress&) = delete;
  Progress& operator=(const Progress&) = delete;

  void Advance(size_t n = 1);
  void Done();
  size_t count() const { return count_.load(); }

 private:
  void Print(size_t count, bool final);

  std::string label_;
  size_t total_;
  std::atomic<size_t> count_{0};
  std::mutex mutex_;
  Timer timer_;
  double last_print_s_ = -1.0;
  size_t last_print_count_ = 0;
  bool done_ = false;
  bool tty_;
  bool enabled_;
};

// Whether Progress displays anything (default true; still nothing at kError). Set once by the CLI
// (off on the other ranks of a distributed run: rank 0 draws the bar).
void SetProgressEnabled(bool enabled);

// True if stderr is a terminal (the bar form of Progress is used).
bool StderrIsTerminal();

}  // namespace mvr
