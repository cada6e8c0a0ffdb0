#include "mvr/stereo/stereo_output.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <vector>

#include "mvr/core/error.h"

namespace mvr {

BitmapF DepthFromDisparity(const BitmapF& disparity, const StereoCalibration& c) {
  MVR_CHECK(disparity.channels == 1);
  MVR_CHECK(c.Valid());
  BitmapF depth(disparity.width, disparity.height, 1);
  const double fb = c.focal * c.baseline;
  for (size_t i = 0; i < disparity.data.size(); ++i) {
    const double d = disparity.data[i] + c.doffs;
    depth.data[i] = std::isfinite(d) && d > 0 ? static_cast<float>(fb / d)
                                              : std::numeric_limits<float>::quiet_NaN();
  }
  return depth;
}

void FiniteRange(const BitmapF& map, double quantile, double* lo, double* hi) {
  std::vector<float> v;
  v.reserve(map.data.size());
  for (float x : map.data) {
    if (std::isfinite(x)) v.push_back(x);
  }
  *lo = *hi = 0;
  if (v.empty()) return;
  const size_t a = static_cast<size_t>(quantile * (v.size() - 1));
  const size_t b = v.size() - 1 - a;
  std::nth_element(v.begin(), v.begin() + a, v.end());
  *lo = v[a];
  std::nth_element(v.begin(), v.begin() + b, v.end());
  *hi = v[b];
}

namespace {

// Polynomial approximation of the turbo colour map (Mikhailov, Google 2019; public domain
// coefficients), t in [0, 1].
void Turbo(double t, uint8_t* rgb) {
  t = std::clamp(t, 0.0, 1.0);
  const double r =
      0.13572138 +
      t * (4.61539260 +
           t * (-42.66032258 + t * (132.13108234 + t * (-152.94239396 + t * 59.28637943))));
  const double g =
      0.09140261 +
      t * (2.19418839 + t * (4.84296658 + t * (-14.18503333 + t * (4.27729857 + t * 2.82956604))));
  const double b =
      0.10667330 +
      t * (12.64194608 +
           t * (-60.58204836 + t * (110.36276771 + t * (-89.90310912 + t * 27.34824973))));
  rgb[0] = static_cast<uint8_t>(std::lround(255 * std::clamp(r, 0.0, 1.0)));
  rgb[1] = static_cast<uint8_t>(std::lround(255 * std::clamp(g, 0.0, 1.0)));
  rgb[2] = static_cast<uint8_t>(std::lround(255 * std::clamp(b, 0.0, 1.0)));
}

}  // namespace

BitmapU8 ColorizeMap(const BitmapF& map, double lo, double hi, bool inverse) {
  MVR_CHECK(map.channels == 1);
  BitmapU8 out(map.width, map.height, 3, 0);
  double a = lo, b = hi;
  if (inverse) {
    a = hi > 0 ? 1.0 / hi : 0.0;
    b = lo > 0 ? 1.0 / lo : 0.0;
  }
  const double span = b - a;
  for (size_t i = 0; i < map.data.size(); ++i) {
    const double v = map.data[i];
    if (!std::isfinite(v) || (inverse && v <= 0)) continue;
    const double u = inverse ? 1.0 / v : v;
    Turbo(span > 0 ? (u - a) / span : 0.5, &out.data[3 * i]);
  }
  return out;
}

PlyData PointCloudFromDepth(const BitmapF& depth, const BitmapU8& colour,
                            const StereoCalibration& c, const Rigid3d& left_from_world,
                            int stride) {
  MVR_CHECK(depth.channels == 1 && stride >= 1);
  const bool has_colour = !colour.empty();
  if (has_colour) MVR_CHECK(colour.width == depth.width && colour.height == depth.height);
  const Rigid3d world_from_left = left_from_world.Inverse();
  PlyData ply;
  for (int y = 0; y < depth.height; y += stride) {
    for (int x = 0; x < depth.width; x += stride) {
      const double z = depth(x, y);
      if (!std::isfinite(z) || z <= 0) continue;
      const Eigen::Vector3d p((x + 0.5 - c.cx) * z / c.focal, (y + 0.5 - c.cy) * z / c.focal, z);
      ply.vertices.push_back((world_from_left * p).cast<float>());
      Eigen::Matrix<uint8_t, 3, 1> rgb(255, 255, 255);
      if (has_colour) {
        if (colour.channels >= 3) {
          rgb = Eigen::Matrix<uint8_t, 3, 1>(colour(x, y, 0), colour(x, y, 1), colour(x, y, 2));
        } else {
          rgb.setConstant(colour(x, y, 0));
        }
      }
      ply.colors.push_back(rgb);
    }
  }
  return ply;
}

}  // namespace mvr
