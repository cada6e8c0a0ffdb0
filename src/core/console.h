// Internal: serialises writes to stderr between log lines and the progress bar.
#pragma once

#include <mutex>

namespace mvr::internal {

std::mutex& ConsoleMutex();
// True while a progress bar occupies the current terminal line (log lines clear it first).
extern bool g_bar_on_line;

}  // namespace mvr::internal
