// The mvrecon CLI is a table from subcommand name to an Add function (main.cpp). An Add function
// registers the subcommand's options with CLI11, bound to an Options struct it owns, and returns
// the function that runs the subcommand by calling one library function. No algorithm lives here.
#pragma once

#include <functional>
#include <string>

#include <CLI/CLI.hpp>

#include "mvr/dist/communicator.h"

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

// Checks the text of an unsigned 64-bit option (a seed) before CLI11 converts it, which would
// wrap -1 to 2^64 - 1 and accept values beyond the type.
inline CLI::Validator Uint64Text() {
  return CLI::Validator(
      [](const std::string& text) -> std::string {
        const bool digits = !text.empty() && text.size() <= 20 &&
                            text.find_first_not_of("0123456789") == std::string::npos;
        // 20 digits reach past 2^64 - 1 = 18446744073709551615: compare as text.
        if (digits && (text.size() < 20 || text <= "18446744073709551615")) return "";
        return "expected an integer in [0, 18446744073709551615], got \"" + text + "\"";
      },
      "");
}

// The processes of this run (main's MPI session): one, unless launched by mpirun or srun.
const Communicator& World();

// Writes `text` to `path` atomically, or to stdout when path is "-" or empty.
void WriteOutput(const std::string& path, const std::string& text);

}  // namespace mvr::tools
