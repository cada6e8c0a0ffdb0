#include "mvr/matching/debug_image.h"

#include <algorithm>
#include <cmath>
#include <unordered_set>

#include "mvr/core/error.h"
#include "mvr/core/random.h"

namespace mvr {
namespace {

void Put(BitmapU8* img, int x, int y, const uint8_t rgb[3], float alpha, int thickness) {
  for (int dy = 0; dy < thickness; ++dy) {
    for (int dx = 0; dx < thickness; ++dx) {
      const int px = x + dx - thickness / 2, py = y + dy - thickness / 2;
      if (px < 0 || py < 0 || px >= img->width || py >= img->height) continue;
      for (int c = 0; c < 3; ++c) {
        uint8_t& v = (*img)(px, py, c);
        v = static_cast<uint8_t>(std::lround((1 - alpha) * v + alpha * rgb[c]));
      }
    }
  }
}

void Line(BitmapU8* img, double x0, double y0, double x1, double y1, const uint8_t rgb[3],
          float alpha, int thickness) {
  const int steps = static_cast<int>(std::ceil(std::max(std::abs(x1 - x0), std::abs(y1 - y0)))) + 1;
  for (int s = 0; s <= steps; ++s) {
    const double t = static_cast<double>(s) / steps;
    Put(img, static_cast<int>(std::floor(x0 + t * (x1 - x0))),
        static_cast<int>(std::floor(y0 + t * (y1 - y0))), rgb, alpha, thickness);
  }
}

void Circle(BitmapU8* img, double cx, double cy, double r, const uint8_t rgb[3], int thickness) {
  const int steps = std::max(8, static_cast<int>(2 * M_PI * r));
  for (int s = 0; s < steps; ++s) {
    const double a = 2 * M_PI * s / steps;
    Put(img, static_cast<int>(std::floor(cx + r * std::cos(a))),
        static_cast<int>(std::floor(cy + r * std::sin(a))), rgb, 1.f, thickness);
  }
}

uint8_t Grey(const BitmapU8& img, int x, int y) {
  if (img.channels == 1) return img(x, y);
  const int v = (299 * img(x, y, 0) + 587 * img(x, y, 1) + 114 * img(x, y, 2)) / 1000;
  return static_cast<uint8_t>(v);
}

uint64_t Key(const FeatureMatch& m) {
  return static_cast<uint64_t>(m.idx1) << 32 | m.idx2;
}

}  // namespace

MatchPicture DrawMatches(const BitmapU8& image1, const BitmapU8& image2,
                         const std::vector<Keypoint>& k1, const std::vector<Keypoint>& k2,
                         const FeatureMatches& raw, const FeatureMatches& inliers,
                         const MatchDrawingOptions& options) {
  MVR_CHECK(options.max_lines >= 0);
  const auto valid = [&](const FeatureMatch& m) {
    return m.idx1 < k1.size() && m.idx2 < k2.size();
  };
  FeatureMatches in, out;
  std::unordered_set<uint64_t> inlier_keys;
  for (const FeatureMatch& m : inliers) {
    if (!valid(m)) continue;
    in.push_back(m);
    inlier_keys.insert(Key(m));
  }
  for (const FeatureMatch& m : raw) {
    if (valid(m) && !inlier_keys.count(Key(m))) out.push_back(m);
  }
  MatchPicture picture;
  picture.num_inliers = static_cast<int>(in.size());
  picture.num_outliers = static_cast<int>(out.size());
  // The lines shared in proportion, each kind keeping a tenth of them when it has that many, so
  // that a few outliers among thousands of inliers still show.
  const int total = picture.num_inliers + picture.num_outliers;
  int max_out = 0;
  if (total > 0) {
    max_out = static_cast<int>(
        std::lround(static_cast<double>(options.max_lines) * picture.num_outliers / total));
    max_out = std::max(max_out, std::min(picture.num_outliers, options.max_lines / 10));
  }
  const std::vector<int> drawn_out = SortedSample(picture.num_outliers, max_out, options.seed);
  const std::vector<int> drawn_in =
      SortedSample(picture.num_inliers, options.max_lines - static_cast<int>(drawn_out.size()),
                   options.seed + 1);
  picture.drawn_inliers = static_cast<int>(drawn_in.size());
  picture.drawn_outliers = static_cast<int>(drawn_out.size());

  const int w = image1.width + image2.width;
  const int h = std::max(image1.height, image2.height);
  BitmapU8& img = picture.image;
  img = BitmapU8(w, h, 3, 0);
  for (int y = 0; y < image1.height; ++y)
    for (int x = 0; x < image1.width; ++x)
      for (int c = 0; c < 3; ++c) img(x, y, c) = Grey(image1, x, y) / 2 + 64;
  for (int y = 0; y < image2.height; ++y)
    for (int x = 0; x < image2.width; ++x)
      for (int c = 0; c < 3; ++c) img(image1.width + x, y, c) = Grey(image2, x, y) / 2 + 64;
  // Lines a pixel wide per thousand pixels of the picture, so that they survive its downscaling
  // to a page's width.
  const int thickness = std::max(1, static_cast<int>(std::lround(std::max(w, h) / 1000.0)));
  const double off = image1.width;
  for (const int i : drawn_out) {
    const FeatureMatch& m = out[i];
    Line(&img, k1[m.idx1].x, k1[m.idx1].y, off + k2[m.idx2].x, k2[m.idx2].y, kOutlierLineColor,
         0.7f, thickness);
  }
  for (const int i : drawn_in) {
    const FeatureMatch& m = in[i];
    Line(&img, k1[m.idx1].x, k1[m.idx1].y, off + k2[m.idx2].x, k2[m.idx2].y, kInlierLineColor, 0.8f,
         thickness);
    Circle(&img, k1[m.idx1].x, k1[m.idx1].y, 3 * thickness, kInlierLineColor, thickness);
    Circle(&img, off + k2[m.idx2].x, k2[m.idx2].y, 3 * thickness, kInlierLineColor, thickness);
  }
  return picture;
}

}  // namespace mvr
