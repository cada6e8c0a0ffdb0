#include "mvr/core/progress.h"

#include <unistd.h>

#include <atomic>
#include <cstdio>

#include "console.h"
#include "mvr/core/logging.h"

namespace mvr {

namespace {
std::atomic<bool> g_progress_enabled{true};
}  // namespace

void SetProgressEnabled(bool enabled) {
  g_progress_enabled.store(enabled);
}

bool StderrIsTerminal() {
  return isatty(fileno(stderr)) != 0;
}

Progress::Progress(std::string label, size_t total)
    : label_(std::move(label)),
      total_(total),
      tty_(StderrIsTerminal()),
      enabled_(g_progress_enabled.load() && LogEnabled(LogLevel::kInfo) && total > 0) {}

Progress::~Progress() {
  try {
    Done();
  } catch (...) {
  }
}

void Progress::Advance(size_t n) {
  const size_t c = count_.fetch_add(n) + n;
  if (!enabled_) return;
  std::unique_lock<std::mutex> lock(mutex_, std::try_to_lock);
  if (!lock.owns_lock() || done_) return;  // another thread is printing; skip this update
  const double t = timer_.ElapsedSeconds();
  if (tty_) {
    if (t - last_print_s_ < 0.1 && c < total_) return;
  } else {
    const bool step = c * 10 / total_ > last_print_count_ * 10 / total_;
    if (!step && t - last_print_s_ < 5.0) return;
    if (c >= total_) return;  // the final line is printed by Done()
  }
  last_print_s_ = t;
  last_print_count_ = c;
  Print(c, false);
}

void Progress::Done() {
  std::lock_guard<std::mutex> lock(mutex_);
  if (done_) return;
  done_ = true;
  if (enabled_) Print(count_.load(), true);
}

void Progress::Print(size_t count, bool final) {
  const double t = timer_.ElapsedSeconds();
  const double frac = total_ ? std::min(1.0, static_cast<double>(count) / total_) : 1.0;
  const double rate = t > 0 ? count / t : 0.0;
  const double eta = (rate > 0 && count < total_) ? (total_ - count) / rate : 0.0;
  std::lock_guard<std::mutex> lock(internal::ConsoleMutex());
  if (tty_) {
    constexpr int kWidth = 30;
    const int filled = static_cast<int>(frac * kWidth + 0.5);
    std::string bar(filled, '#');
    bar.resize(kWidth, '.');
    std::fprintf(stderr, "\r\033[K%s [%s] %zu/%zu %.1fs", label_.c_str(), bar.c_str(), count,
                 total_, t);
    if (!final && eta > 0) std::fprintf(stderr, " eta %.1fs", eta);
    if (final) {
      std::fputc('\n', stderr);
      internal::g_bar_on_line = false;
    } else {
      internal::g_bar_on_line = true;
    }
  } else {
    std::fprintf(stderr, "[progress] %s %zu/%zu (%3.0f%%) %.1fs%s\n", label_.c_str(), count, total_,
                 100.0 * frac, t, final ? " done" : "");
  }
  std::fflush(stderr);
}

}  // namespace mvr
