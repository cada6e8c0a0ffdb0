#include "mvr/matching/debug_image.h"

#include <algorithm>
#include <cmath>

namespace mvr {
namespace {

void Put(BitmapU8* img, int x, int y, const uint8_t rgb[3], float alpha) {
  if (x < 0 || y < 0 || x >= img->width || y >= img->height) return;
  for (int c = 0; c < 3; ++c) {
    uint8_t& v = (*img)(x, y, c);
    v = static_cast<uint8_t>(std::lround((1 - alpha) * v + alpha * rgb[c]));
  }
}

void Line(BitmapU8* img, double x0, double y0, double x1, double y1, const uint8_t rgb[3],
          float alpha) {
  const int steps = static_cast<int>(std::ceil(std::max(std::abs(x1 - x0), std::abs(y1 - y0)))) + 1;
  for (int s = 0; s <= steps; ++s) {
    const double t = static_cast<double>(s) / steps;
    Put(img, static_cast<int>(std::floor(x0 + t * (x1 - x0))),
        static_cast<int>(std::floor(y0 + t * (y1 - y0))), rgb, alpha);
  }
}

void Circle(BitmapU8* img, double cx, double cy, double r, const uint8_t rgb[3]) {
  const int steps = std::max(8, static_cast<int>(2 * M_PI * r));
  for (int s = 0; s < steps; ++s) {
    const double a = 2 * M_PI * s / steps;
    Put(img, static_cast<int>(std::floor(cx + r * std::cos(a))),
        static_cast<int>(std::floor(cy + r * std::sin(a))), rgb, 1.f);
  }
}

uint8_t Grey(const BitmapU8& img, int x, int y) {
  if (img.channels == 1) return img(x, y);
  const int v = (299 * img(x, y, 0) + 587 * img(x, y, 1) + 114 * img(x, y, 2)) / 1000;
  return static_cast<uint8_t>(v);
}

}  // namespace

BitmapU8 DrawMatches(const BitmapU8& image1, const BitmapU8& image2,
                     const std::vector<Keypoint>& k1, const std::vector<Keypoint>& k2,
                     const FeatureMatches& raw, const FeatureMatches& inliers) {
  const int w = image1.width + image2.width;
  const int h = std::max(image1.height, image2.height);
  BitmapU8 out(w, h, 3, 0);
  for (int y = 0; y < image1.height; ++y)
    for (int x = 0; x < image1.width; ++x)
      for (int c = 0; c < 3; ++c) out(x, y, c) = Grey(image1, x, y) / 2 + 64;
  for (int y = 0; y < image2.height; ++y)
    for (int x = 0; x < image2.width; ++x)
      for (int c = 0; c < 3; ++c) out(image1.width + x, y, c) = Grey(image2, x, y) / 2 + 64;
  const uint8_t red[3] = {230, 40, 40}, green[3] = {40, 230, 60};
  const double off = image1.width;
  for (const FeatureMatch& m : raw) {
    if (m.idx1 >= k1.size() || m.idx2 >= k2.size()) continue;
    Line(&out, k1[m.idx1].x, k1[m.idx1].y, off + k2[m.idx2].x, k2[m.idx2].y, red, 0.35f);
  }
  for (const FeatureMatch& m : inliers) {
    if (m.idx1 >= k1.size() || m.idx2 >= k2.size()) continue;
    Line(&out, k1[m.idx1].x, k1[m.idx1].y, off + k2[m.idx2].x, k2[m.idx2].y, green, 0.8f);
    Circle(&out, k1[m.idx1].x, k1[m.idx1].y, 3, green);
    Circle(&out, off + k2[m.idx2].x, k2[m.idx2].y, 3, green);
  }
  return out;
}

}  // namespace mvr
