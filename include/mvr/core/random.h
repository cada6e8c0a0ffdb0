// Seeded random numbers. There is no global generator: every component that draws random numbers
// takes a seed in its Options and owns an Rng, so the same input and seed give the same output.
#pragma once

#include <cstdint>
#include <random>
#include <vector>

namespace mvr {

class Rng {
 public:
  explicit Rng(uint64_t seed = 0) : engine_(seed) {}
  // Uniform in [lo, hi).
  double Uniform(double lo = 0.0, double hi = 1.0) {
    return lo + (hi - lo) * std::uniform_real_distribution<double>(0.0, 1.0)(engine_);
  }
  // Uniform integer in [lo, hi] (inclusive).
  int64_t UniformInt(int64_t lo, int64_t hi) {
    return std::uniform_int_distribution<int64_t>(lo, hi)(engine_);
  }
  double Normal(double mean = 0.0, double stddev = 1.0) {
    return std::normal_distribution<double>(mean, stddev)(engine_);
  }
  // k distinct indices from [0, n), in random order (k <= n).
  void SampleIndices(int n, int k, std::vector<int>* out);
  std::mt19937_64& engine() { return engine_; }

 private:
  std::mt19937_64 engine_;
};

// At most max_count of the indices [0, n), distinct and ascending: all of them when
// n <= max_count, else a uniform sample drawn with `seed` (the same for the same arguments).
// Pictures draw such a subset of many keypoints or matches to stay readable.
std::vector<int> SortedSample(int n, int max_count, uint64_t seed);

}  // namespace mvr
