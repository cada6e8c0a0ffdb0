#include "mvr/core/logging.h"

#include <atomic>
#include <cstdio>

#include "console.h"

namespace mvr {
namespace internal {

std::mutex& ConsoleMutex() {
  static std::mutex mutex;
  return mutex;
}
bool g_bar_on_line = false;

}  // namespace internal

namespace {
std::atomic<int> g_level{static_cast<int>(LogLevel::kInfo)};
std::string& Prefix() {
  static std::string prefix;
  return prefix;
}
}  // namespace

void SetLogPrefix(const std::string& prefix) {
  Prefix() = prefix;
}

void SetLogLevel(LogLevel level) {
  g_level.store(static_cast<int>(level));
}
LogLevel GetLogLevel() {
  return static_cast<LogLevel>(g_level.load());
}

void LogMessage(LogLevel level, const std::string& message) {
  static const char* kTags[] = {"error", "warning", "info", "debug"};
  std::lock_guard<std::mutex> lock(internal::ConsoleMutex());
  if (internal::g_bar_on_line) {
    std::fputs("\r\033[K", stderr);
    internal::g_bar_on_line = false;
  }
  std::fprintf(stderr, "[%s] %s%s\n", kTags[static_cast<int>(level)], Prefix().c_str(),
               message.c_str());
  std::fflush(stderr);
}

}  // namespace mvr
