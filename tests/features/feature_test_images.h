// Synthetic images with exact geometry for the feature tests.
#pragma once

#include <algorithm>
#include <cmath>

#include <Eigen/Core>
#include <Eigen/LU>

#include "mvr/core/bitmap.h"
#include "mvr/core/random.h"

namespace mvr::test {

// Random blobs of many sizes on grey plus fine noise: a texture with SIFT features at all scales.
inline BitmapU8 MakeBlobTexture(int w, int h, uint64_t seed, int num_blobs = 1500) {
  Rng rng(seed);
  std::vector<float> img(static_cast<size_t>(w) * h, 128.f);
  for (int b = 0; b < num_blobs; ++b) {
    const double cx = rng.Uniform(0, w), cy = rng.Uniform(0, h);
    const double s = std::exp(rng.Uniform(std::log(1.2), std::log(12.0)));
    const double a = rng.Uniform(-80, 80);
    const int r = static_cast<int>(3 * s) + 1;
    for (int y = std::max(0, static_cast<int>(cy) - r); y < std::min(h, static_cast<int>(cy) + r);
         ++y) {
      for (int x = std::max(0, static_cast<int>(cx) - r); x < std::min(w, static_cast<int>(cx) + r);
           ++x) {
        const double d2 = (x + 0.5 - cx) * (x + 0.5 - cx) + (y + 0.5 - cy) * (y + 0.5 - cy);
        img[static_cast<size_t>(y) * w + x] += static_cast<float>(a * std::exp(-d2 / (2 * s * s)));
      }
    }
  }
  BitmapU8 out(w, h, 1);
  for (size_t i = 0; i < img.size(); ++i) {
    out.data[i] = static_cast<uint8_t>(std::clamp(img[i] + rng.Normal(0, 1.0), 0.0, 255.0));
  }
  return out;
}

// dst(p) = src(H^-1 p) with bilinear interpolation, COLMAP pixel convention (H maps continuous
// coordinates with the corner at (0, 0)); outside: `fill`.
inline BitmapU8 WarpHomography(const BitmapU8& src, const Eigen::Matrix3d& H, int w, int h,
                               uint8_t fill = 128) {
  const Eigen::Matrix3d Hinv = H.inverse();
  BitmapU8 dst(w, h, 1, fill);
  for (int y = 0; y < h; ++y) {
    for (int x = 0; x < w; ++x) {
      const Eigen::Vector3d p = Hinv * Eigen::Vector3d(x + 0.5, y + 0.5, 1.0);
      const double sx = p.x() / p.z() - 0.5, sy = p.y() / p.z() - 0.5;
      const int x0 = static_cast<int>(std::floor(sx)), y0 = static_cast<int>(std::floor(sy));
      if (x0 < 0 || y0 < 0 || x0 + 1 >= src.width || y0 + 1 >= src.height) continue;
      const double fx = sx - x0, fy = sy - y0;
      const double v = (1 - fx) * (1 - fy) * src(x0, y0) + fx * (1 - fy) * src(x0 + 1, y0) +
                       (1 - fx) * fy * src(x0, y0 + 1) + fx * fy * src(x0 + 1, y0 + 1);
      dst(x, y) = static_cast<uint8_t>(std::clamp(std::round(v), 0.0, 255.0));
    }
  }
  return dst;
}

inline Eigen::Vector2d ApplyH(const Eigen::Matrix3d& H, double x, double y) {
  const Eigen::Vector3d p = H * Eigen::Vector3d(x, y, 1.0);
  return p.hnormalized();
}

}  // namespace mvr::test
