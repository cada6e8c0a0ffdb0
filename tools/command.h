// The mvrecon CLI is a table from subcommand name to an Add function (main.cpp). An Add function
// registers the subcommand's options with CLI11, bound to an Options struct it owns, and returns
// the function that runs the subcommand by calling one library function. No algorithm lives here.
#pragma once

#include <functional>
#include <string>

#include <CLI/CLI.hpp>

namespace mvr::tools {

// Returns the process exit code: 0 success, 1 failure (usage errors are CLI11's, exit code 2).
using RunFn = std::function<int()>;

struct CommandEntry {
  const char* name;
  const char* summary;
  // Adds options to `sub` (already created with name and summary) and returns what runs it.
  RunFn (*add)(CLI::App* sub);
};

constexpr int kExitOk = 0;
constexpr int kExitFailed = 1;
constexpr int kExitUsage = 2;

// Writes `text` to `path` atomically, or to stdout when path is "-" or empty.
void WriteOutput(const std::string& path, const std::string& text);

}  // namespace mvr::tools
