#include "synth/noise.h"

#include "mvr/core/cpu.h"

#include <algorithm>
#include <cmath>

#include <Eigen/Geometry>

namespace mvr::synth {
namespace {

inline float Fade(float t) {
  return t * t * t * (t * (t * 6.0f - 15.0f) + 10.0f);
}

// Dot product of one of the 12 cube-edge gradients (chosen by h) with (x, y, z).
inline float Grad(uint32_t h, float x, float y, float z) {
  h &= 15u;
  const float u = h < 8u ? x : y;
  const float v = h < 4u ? y : (h == 12u || h == 14u ? x : z);
  return ((h & 1u) ? -u : u) + ((h & 2u) ? -v : v);
}

inline float Lerp(float a, float b, float t) {
  return a + t * (b - a);
}

// Rotation applied between octaves (about the axis (1, 2, 3), 37 degrees) so that the lattice
// directions of successive octaves do not line up.
struct OctaveRotation {
  float m[9];
  OctaveRotation() {
    const Eigen::Matrix3f r =
        Eigen::AngleAxisf(37.0f * 3.14159265f / 180.0f, Eigen::Vector3f(1, 2, 3).normalized())
            .toRotationMatrix();
    for (int i = 0; i < 9; ++i) m[i] = r(i / 3, i % 3);
  }
};
const OctaveRotation kRotation;

}  // namespace

float GradientNoise(float x, float y, float z, uint32_t seed) {
  const float fx = std::floor(x), fy = std::floor(y), fz = std::floor(z);
  const int32_t ix = static_cast<int32_t>(fx), iy = static_cast<int32_t>(fy),
                iz = static_cast<int32_t>(fz);
  const float dx = x - fx, dy = y - fy, dz = z - fz;
  const uint32_t hx0 = static_cast<uint32_t>(ix) * 0x8da6b343u, hx1 = hx0 + 0x8da6b343u;
  const uint32_t hy0 = static_cast<uint32_t>(iy) * 0xd8163841u, hy1 = hy0 + 0xd8163841u;
  const uint32_t hz0 = (static_cast<uint32_t>(iz) * 0xcb1ab31fu) ^ seed,
                 hz1 = ((static_cast<uint32_t>(iz) + 1u) * 0xcb1ab31fu) ^ seed;
  const float u = Fade(dx), v = Fade(dy), w = Fade(dz);
  const float n000 = Grad(Fmix32(hx0 ^ hy0 ^ hz0), dx, dy, dz);
  const float n100 = Grad(Fmix32(hx1 ^ hy0 ^ hz0), dx - 1, dy, dz);
  const float n010 = Grad(Fmix32(hx0 ^ hy1 ^ hz0), dx, dy - 1, dz);
  const float n110 = Grad(Fmix32(hx1 ^ hy1 ^ hz0), dx - 1, dy - 1, dz);
  const float n001 = Grad(Fmix32(hx0 ^ hy0 ^ hz1), dx, dy, dz - 1);
  const float n101 = Grad(Fmix32(hx1 ^ hy0 ^ hz1), dx - 1, dy, dz - 1);
  const float n011 = Grad(Fmix32(hx0 ^ hy1 ^ hz1), dx, dy - 1, dz - 1);
  const float n111 = Grad(Fmix32(hx1 ^ hy1 ^ hz1), dx - 1, dy - 1, dz - 1);
  const float x00 = Lerp(n000, n100, u), x10 = Lerp(n010, n110, u);
  const float x01 = Lerp(n001, n101, u), x11 = Lerp(n011, n111, u);
  return Lerp(Lerp(x00, x10, v), Lerp(x01, x11, v), w);
}

float OctaveStack::Eval(const Eigen::Vector3f& p, float footprint) const {
  // Octave positions, weights and seeds first; then the noise of all octaves at once (8 lanes of
  // AVX2 where available); then the weighted sum, in octave order.
  constexpr int kMaxOctaves = 16;
  alignas(32) float xs[kMaxOctaves] = {}, ys[kMaxOctaves] = {}, zs[kMaxOctaves] = {};
  alignas(32) float ns[kMaxOctaves];
  alignas(32) uint32_t seeds[kMaxOctaves] = {};
  float weights[kMaxOctaves];
  float x = p.x(), y = p.y(), z = p.z();
  float amplitude = 1.0f, frequency = 1.0f, norm2 = 0.0f;
  const float* m = kRotation.m;
  const int count = std::min(octaves, kMaxOctaves);
  int active = 0;
  for (int k = 0; k < count; ++k) {
    norm2 += amplitude * amplitude;
    // An octave is kept fully while a pixel covers at most 0.75 of its periods and faded out
    // linearly until it covers 1.5 (the box filter of the pixel would average it away, and the
    // supersamples could not resolve it without aliasing); finer octaves are skipped (they
    // still count in the norm, so that the contrast of a distant surface does not grow).
    float weight = 1.0f;
    if (footprint > 0.0f) {
      const float cycles = frequency * footprint;
      if (cycles >= 1.5f) {
        amplitude *= gain;
        continue;
      }
      weight = std::min(1.0f, 2.0f - cycles * (4.0f / 3.0f));
    }
    xs[active] = x;
    ys[active] = y;
    zs[active] = z;
    seeds[active] = seed + 0x9e3779b9u * static_cast<uint32_t>(k);
    weights[active] = amplitude * weight;
    ++active;
    amplitude *= gain;
    frequency *= lacunarity;
    const float rx = m[0] * x + m[1] * y + m[2] * z;
    const float ry = m[3] * x + m[4] * y + m[5] * z;
    const float rz = m[6] * x + m[7] * y + m[8] * z;
    x = rx * lacunarity;
    y = ry * lacunarity;
    z = rz * lacunarity;
  }
  GradientNoiseBatch(xs, ys, zs, seeds, active, ns);
  // One octave of gradient noise has a standard deviation of 0.27; |noise| has mean 0.22 and
  // standard deviation 0.156. Octaves are nearly independent, so dividing by the root of the sum
  // of squared amplitudes gives about unit variance.
  float sum = 0.0f;
  for (int k = 0; k < active; ++k) {
    float n = ns[k];
    if (absolute) n = (std::abs(n) - 0.22f) * (0.27f / 0.156f);
    sum += weights[k] * n;
  }
  return norm2 > 0.0f ? sum / (0.27f * std::sqrt(norm2)) : 0.0f;
}

void GradientNoiseBatch(const float* x, const float* y, const float* z, const uint32_t* seeds,
                        int n, float* out) {
  const bool avx2 = CpuHasAvx2();
  int i = 0;
  if (avx2) {
    for (; i + 8 <= n; i += 8) GradientNoise8Avx2(x + i, y + i, z + i, seeds + i, out + i);
    if (i < n) {
      alignas(32) float px[8] = {}, py[8] = {}, pz[8] = {}, po[8];
      alignas(32) uint32_t ps[8] = {};
      for (int k = i; k < n; ++k) {
        px[k - i] = x[k];
        py[k - i] = y[k];
        pz[k - i] = z[k];
        ps[k - i] = seeds[k];
      }
      GradientNoise8Avx2(px, py, pz, ps, po);
      for (int k = i; k < n; ++k) out[k] = po[k - i];
    }
    return;
  }
  for (; i < n; ++i) out[i] = GradientNoise(x[i], y[i], z[i], seeds[i]);
}

}  // namespace mvr::synth
