// Small utilities of core without a header-worth of their own: rng sampling, memory, hashing, cpu
// features, enum names.
#include <sys/resource.h>

#include <algorithm>
#include <cstdio>
#include <fstream>
#include <numeric>

#include "mvr/core/cpu.h"
#include "mvr/core/error.h"
#include "mvr/core/features.h"
#include "mvr/core/hash.h"
#include "mvr/core/random.h"
#include "mvr/core/timer.h"

namespace mvr {

void Rng::SampleIndices(int n, int k, std::vector<int>* out) {
  MVR_CHECK(k >= 0 && k <= n);
  out->clear();
  if (k * 4 < n) {
    // Rejection sampling: fast for small samples from large sets (RANSAC).
    while (static_cast<int>(out->size()) < k) {
      const int i = static_cast<int>(UniformInt(0, n - 1));
      if (std::find(out->begin(), out->end(), i) == out->end()) out->push_back(i);
    }
    return;
  }
  std::vector<int> all(n);
  std::iota(all.begin(), all.end(), 0);
  for (int i = 0; i < k; ++i) {
    const int j = static_cast<int>(UniformInt(i, n - 1));
    std::swap(all[i], all[j]);
  }
  out->assign(all.begin(), all.begin() + k);
}

std::vector<int> SortedSample(int n, int max_count, uint64_t seed) {
  MVR_CHECK(n >= 0 && max_count >= 0);
  std::vector<int> out;
  if (n <= max_count) {
    out.resize(n);
    std::iota(out.begin(), out.end(), 0);
    return out;
  }
  Rng(seed).SampleIndices(n, max_count, &out);
  std::sort(out.begin(), out.end());
  return out;
}

size_t PeakMemoryBytes() {
  // VmHWM (resettable through clear_refs) where /proc is available, else getrusage's lifetime peak.
  std::ifstream status("/proc/self/status");
  std::string line;
  while (std::getline(status, line)) {
    if (line.rfind("VmHWM:", 0) == 0)
      return static_cast<size_t>(std::stoull(line.substr(6))) * 1024;
  }
  struct rusage usage;
  if (getrusage(RUSAGE_SELF, &usage) != 0) return 0;
  return static_cast<size_t>(usage.ru_maxrss) * 1024;  // Linux reports kilobytes
}

void ResetPeakMemory() {
  std::ofstream clear("/proc/self/clear_refs");
  if (clear) clear << "5";
}

Hasher& Hasher::Add(const void* data, size_t size) {
  const auto* p = static_cast<const unsigned char*>(data);
  uint64_t h = state_;
  for (size_t i = 0; i < size; ++i) {
    h ^= p[i];
    h *= 0x100000001b3ull;
  }
  state_ = h;
  return *this;
}

Hasher& Hasher::Add(std::string_view s) {
  const uint64_t n = s.size();
  Add(&n, sizeof(n));
  return Add(s.data(), s.size());
}

Hasher& Hasher::AddFile(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw InputError(path, "cannot open file for hashing");
  char buf[1 << 16];
  while (in) {
    in.read(buf, sizeof(buf));
    Add(buf, static_cast<size_t>(in.gcount()));
  }
  return *this;
}

std::string Hasher::HexDigest() const {
  char buf[17];
  std::snprintf(buf, sizeof(buf), "%016llx", static_cast<unsigned long long>(state_));
  return buf;
}

const char* TwoViewConfigName(TwoViewConfig config) {
  switch (config) {
    case TwoViewConfig::kUndefined:
      return "undefined";
    case TwoViewConfig::kDegenerate:
      return "degenerate";
    case TwoViewConfig::kCalibrated:
      return "calibrated";
    case TwoViewConfig::kUncalibrated:
      return "uncalibrated";
    case TwoViewConfig::kPlanar:
      return "planar";
    case TwoViewConfig::kPanoramic:
      return "panoramic";
    case TwoViewConfig::kPlanarOrPanoramic:
      return "planar_or_panoramic";
  }
  return "unknown";
}

}  // namespace mvr
