// Hash-based random numbers and gradient noise for the renderer (internal to synth).
//
// Nothing here keeps state between calls: a random number is a hash of its key (seed, view,
// pixel, sample), so results never depend on the order in which threads run. The gradient noise
// hashes integer lattice coordinates directly (no permutation table), so it does not repeat.
#pragma once

#include <cmath>
#include <cstdint>

#include <Eigen/Core>

namespace mvr::synth {

inline uint32_t Fmix32(uint32_t h) {
  h ^= h >> 16;
  h *= 0x85ebca6bu;
  h ^= h >> 13;
  h *= 0xc2b2ae35u;
  h ^= h >> 16;
  return h;
}

inline uint64_t Mix64(uint64_t z) {
  z = (z ^ (z >> 30)) * 0xbf58476d1ce4e5b9ull;
  z = (z ^ (z >> 27)) * 0x94d049bb133111ebull;
  return z ^ (z >> 31);
}

// Key of a stream of random numbers: hash of its parts.
inline uint64_t StreamKey(uint64_t a, uint64_t b = 0, uint64_t c = 0, uint64_t d = 0) {
  uint64_t h = Mix64(a + 0x9e3779b97f4a7c15ull);
  h = Mix64(h ^ (b + 0x632be59bd9b4e019ull));
  h = Mix64(h ^ (c + 0x8cb92ba72f3d8dd7ull));
  return Mix64(h ^ (d + 0x2545f4914f6cdd1dull));
}

// A counter-based generator: the n-th number of a stream is Mix64(key + n * golden).
class StreamRng {
 public:
  explicit StreamRng(uint64_t key) : state_(key) {}
  uint64_t Next() {
    state_ += 0x9e3779b97f4a7c15ull;
    return Mix64(state_);
  }
  // Uniform in [0, 1).
  double Uniform() { return static_cast<double>(Next() >> 11) * (1.0 / 9007199254740992.0); }
  float UniformF() { return static_cast<float>(Next() >> 40) * (1.0f / 16777216.0f); }
  // Standard normal (Marsaglia's polar method: no trigonometry, two values per logarithm).
  double Normal() {
    if (has_spare_) {
      has_spare_ = false;
      return spare_;
    }
    double u, v, s;
    do {
      u = 2.0 * Uniform() - 1.0;
      v = 2.0 * Uniform() - 1.0;
      s = u * u + v * v;
    } while (s >= 1.0 || s == 0.0);
    const double f = std::sqrt(-2.0 * std::log(s) / s);
    spare_ = v * f;
    has_spare_ = true;
    return u * f;
  }

 private:
  uint64_t state_;
  double spare_ = 0.0;
  bool has_spare_ = false;
};

// Improved-Perlin-style gradient noise at (x, y, z); values in about [-1, 1], zero at lattice
// points, C2 continuous. `seed` selects an independent noise field.
float GradientNoise(float x, float y, float z, uint32_t seed);

// GradientNoise at n points (AVX2 when the CPU has it; bit-identical to the scalar function).
void GradientNoiseBatch(const float* x, const float* y, const float* z, const uint32_t* seeds,
                        int n, float* out);
// The AVX2 kernel behind it (noise_avx2.cpp): 8 points.
void GradientNoise8Avx2(const float* x, const float* y, const float* z, const uint32_t* seeds,
                        float* out);

// Parameters of a sum of octaves, precomputed once per texture.
struct OctaveStack {
  int octaves = 8;
  float lacunarity = 2.0f;
  float gain = 0.5f;
  uint32_t seed = 0;
  bool absolute = false;  // turbulence: sum of |noise|

  // Sum over octaves k of gain^k * noise(lacunarity^k * R^k * p), scaled to about zero mean and
  // unit standard deviation (values beyond +-3 are rare). `footprint` (the size of a pixel on the
  // surface, in the units of p) fades out the octaves finer than the pixel (and skips them),
  // which anti-aliases and saves time; 0 = all octaves.
  float Eval(const Eigen::Vector3f& p, float footprint) const;
};

}  // namespace mvr::synth
