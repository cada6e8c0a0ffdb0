// Shared by the libFuzzer targets (one per parser of outside bytes, see README "Fuzzing"). A
// parser may refuse its input only with mvr::InputError (or OptionError for options) whose message
// names the file; anything else - a crash, a sanitizer report, another exception, a leak, a
// timeout, an allocation over libFuzzer's -malloc_limit_mb - is a finding.
#pragma once

#include <unistd.h>

#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <string>
#include <vector>

#include "mvr/core/error.h"

namespace mvr::fuzz {

// A folder of this process (libFuzzer's -jobs/-workers run several), in RAM where there is one:
// the path readers get their input through it. Removed at exit.
inline const std::string& ScratchDir() {
  // Never destroyed: the atexit handler below runs after static destructors would have.
  static const std::string* dir = [] {
    const char* base = std::filesystem::is_directory("/dev/shm") ? "/dev/shm" : "/tmp";
    auto* d = new std::string(std::string(base) + "/mvr-fuzz-" + std::to_string(::getpid()));
    std::filesystem::create_directories(*d);
    std::atexit([] {
      std::error_code ec;
      std::filesystem::remove_all(ScratchDir(), ec);
    });
    return d;
  }();
  return *dir;
}

inline std::string ScratchPath(const std::string& name) {
  return ScratchDir() + "/" + name;
}

inline void WriteBytes(const std::string& path, const std::string& bytes) {
  std::ofstream out(path, std::ios::binary | std::ios::trunc);
  out.write(bytes.data(), static_cast<std::streamsize>(bytes.size()));
  if (!out) {
    std::fprintf(stderr, "fuzz: cannot write %s\n", path.c_str());
    std::abort();
  }
}

// The input split at every occurrence of `separator` into exactly `n` parts (the last takes the
// rest; missing parts are empty): how one input carries the files of a model folder.
inline std::vector<std::string> SplitParts(const std::string& data, const std::string& separator,
                                           size_t n) {
  std::vector<std::string> parts;
  size_t pos = 0;
  while (parts.size() + 1 < n) {
    const size_t at = data.find(separator, pos);
    if (at == std::string::npos) break;
    parts.push_back(data.substr(pos, at - pos));
    pos = at + separator.size();
  }
  parts.push_back(data.substr(std::min(pos, data.size())));
  parts.resize(n);
  return parts;
}

// An error that does not say which file it is about is a finding too. With MVR_FUZZ_SHOW_ERRORS
// set, every refusal is printed (to see what the seeds and a corpus reach).
inline void ExpectNamesFile(const mvr::Error& e, const std::string& name) {
  if (std::getenv("MVR_FUZZ_SHOW_ERRORS")) std::fprintf(stderr, "fuzz: refused: %s\n", e.what());
  if (std::string(e.what()).find(name) == std::string::npos) {
    std::fprintf(stderr, "fuzz: error does not name %s: %s\n", name.c_str(), e.what());
    std::abort();
  }
}

}  // namespace mvr::fuzz
