#include "mvr/stereo/synthetic_pair.h"

#include <algorithm>
#include <cmath>
#include <limits>

#include "mvr/core/error.h"
#include "mvr/core/random.h"

namespace mvr {
namespace {

// Value noise: a random lattice with spacing `scale`, bilinearly interpolated (continuous, so that
// both views sample the same surface exactly at any sub-pixel position).
double LatticeValue(uint64_t seed, int64_t i, int64_t j) {
  uint64_t h = seed * 0x9E3779B97F4A7C15ull ^ (static_cast<uint64_t>(i) * 0xBF58476D1CE4E5B9ull) ^
               (static_cast<uint64_t>(j) * 0x94D049BB133111EBull);
  h ^= h >> 31;
  h *= 0xD6E8FEB86659FD93ull;
  h ^= h >> 32;
  return static_cast<double>(h & 0xFFFFFF) / static_cast<double>(0xFFFFFF) - 0.5;
}

double Texture(const SyntheticLayer& l, double x, double y) {
  if (!l.textured) return l.grey;
  const double u = x / l.texture_scale, v = y / l.texture_scale;
  const double fu = std::floor(u), fv = std::floor(v);
  const int64_t i = static_cast<int64_t>(fu), j = static_cast<int64_t>(fv);
  const double a = u - fu, b = v - fv;
  const double s = (1 - a) * (1 - b) * LatticeValue(l.texture_seed, i, j) +
                   a * (1 - b) * LatticeValue(l.texture_seed, i + 1, j) +
                   (1 - a) * b * LatticeValue(l.texture_seed, i, j + 1) +
                   a * b * LatticeValue(l.texture_seed, i + 1, j + 1);
  // A coarser octave for large-scale variation.
  const double u2 = x / (4 * l.texture_scale), v2 = y / (4 * l.texture_scale);
  const double fu2 = std::floor(u2), fv2 = std::floor(v2);
  const int64_t i2 = static_cast<int64_t>(fu2), j2 = static_cast<int64_t>(fv2);
  const double a2 = u2 - fu2, b2 = v2 - fv2;
  const uint64_t seed2 = l.texture_seed + 0x1234567;
  const double s2 = (1 - a2) * (1 - b2) * LatticeValue(seed2, i2, j2) +
                    a2 * (1 - b2) * LatticeValue(seed2, i2 + 1, j2) +
                    (1 - a2) * b2 * LatticeValue(seed2, i2, j2 + 1) +
                    a2 * b2 * LatticeValue(seed2, i2 + 1, j2 + 1);
  return l.grey + l.texture_contrast * (1.4 * s + 0.8 * s2);
}

uint8_t ToByte(double v) {
  return static_cast<uint8_t>(std::clamp(std::lround(v), 0l, 255l));
}

}  // namespace

SyntheticStereoPair MakeSyntheticStereoPair(const SyntheticStereoOptions& o) {
  MVR_CHECK(o.width > 0 && o.height > 0 && !o.layers.empty());
  for (const SyntheticLayer& l : o.layers) MVR_CHECK(l.dx < 0.9);  // the right view must not fold
  const int w = o.width, h = o.height;
  SyntheticStereoPair p;
  p.left = BitmapU8(w, h, 1);
  p.right = BitmapU8(w, h, 1);
  p.disparity = BitmapF(w, h, 1);
  p.layer = BitmapU8(w, h, 1);
  Rng rng(o.seed);
  auto noise = [&] { return o.noise_sigma > 0 ? rng.Normal(0, o.noise_sigma) : 0.0; };
  for (int y = 0; y < h; ++y) {
    for (int x = 0; x < w; ++x) {
      // Left view: the visible layer is the one with the largest disparity covering (x, y).
      int best = -1;
      double best_d = -std::numeric_limits<double>::infinity();
      for (size_t i = 0; i < o.layers.size(); ++i) {
        const SyntheticLayer& l = o.layers[i];
        if (x < l.x0 || x >= l.x1 || y < l.y0 || y >= l.y1) continue;
        const double d = l.d0 + l.dx * x + l.dy * y;
        if (d > best_d) {
          best_d = d;
          best = static_cast<int>(i);
        }
      }
      MVR_CHECK(best >= 0);
      p.disparity(x, y) = static_cast<float>(best_d);
      p.layer(x, y) = static_cast<uint8_t>(best);
      p.left(x, y) = ToByte(Texture(o.layers[best], x, y) + noise());
    }
  }
  for (int y = 0; y < h; ++y) {
    for (int xr = 0; xr < w; ++xr) {
      // Right pixel xr sees the left-view point x with x - d(x) = xr on each layer.
      int best = -1;
      double best_d = -std::numeric_limits<double>::infinity(), best_x = 0;
      for (size_t i = 0; i < o.layers.size(); ++i) {
        const SyntheticLayer& l = o.layers[i];
        if (y < l.y0 || y >= l.y1) continue;
        const double x = (xr + l.d0 + l.dy * y) / (1.0 - l.dx);
        if (x < l.x0 || x >= l.x1) continue;
        const double d = l.d0 + l.dx * x + l.dy * y;
        if (d > best_d) {
          best_d = d;
          best = static_cast<int>(i);
          best_x = x;
        }
      }
      p.right(xr, y) = best < 0 ? 0 : ToByte(Texture(o.layers[best], best_x, y) + noise());
    }
  }
  return p;
}

SyntheticStereoOptions ClutteredStereoScene(int width, int height, int max_disparity,
                                            uint64_t seed) {
  SyntheticStereoOptions o;
  o.width = width;
  o.height = height;
  o.noise_sigma = 1.5;
  o.seed = seed;
  Rng rng(seed);
  const double D = max_disparity;
  SyntheticLayer bg;
  bg.d0 = 0.12 * D;
  bg.dx = 0.1 * D / width;
  bg.dy = 0.15 * D / height;
  bg.texture_seed = seed * 10 + 1;
  bg.texture_scale = 2.5;
  o.layers.push_back(bg);
  for (int i = 0; i < 7; ++i) {
    SyntheticLayer l;
    const double bw = rng.Uniform(0.12, 0.3) * width, bh = rng.Uniform(0.12, 0.35) * height;
    l.x0 = rng.Uniform(0, width - bw);
    l.y0 = rng.Uniform(0, height - bh);
    l.x1 = l.x0 + bw;
    l.y1 = l.y0 + bh;
    const double dc = rng.Uniform(0.3, 0.88) * D;
    l.dx = i % 2 ? rng.Uniform(-0.08, 0.08) : 0.0;
    l.dy = i % 3 == 0 ? rng.Uniform(-0.06, 0.06) : 0.0;
    l.d0 = dc - l.dx * (l.x0 + bw / 2) - l.dy * (l.y0 + bh / 2);
    l.texture_seed = seed * 10 + 2 + i;
    l.texture_scale = rng.Uniform(1.5, 4.0);
    l.texture_contrast = rng.Uniform(50, 100);
    l.grey = rng.Uniform(80, 170);
    o.layers.push_back(l);
  }
  return o;
}

}  // namespace mvr
