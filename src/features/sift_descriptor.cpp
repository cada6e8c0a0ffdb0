#include "features/sift_descriptor.h"

#include <algorithm>
#include <cmath>
#include <numeric>

namespace mvr::features_internal {
namespace {
constexpr float kTwoPiF = 6.28318530717958647692f;
constexpr int kOriBins = 36;
}  // namespace

int ComputeOrientations(const GradientView& g, float x, float y, float sigma, int max_orientations,
                        float* angles) {
  const float sw = 1.5f * sigma;
  const int radius = std::max(1, static_cast<int>(std::lround(3.f * sw)));
  const int ix = static_cast<int>(std::lround(x)), iy = static_cast<int>(std::lround(y));
  const int x0 = std::max(1, ix - radius), x1 = std::min(g.width - 2, ix + radius);
  const int y0 = std::max(1, iy - radius), y1 = std::min(g.height - 2, iy + radius);
  if (x0 > x1 || y0 > y1) return 0;
  const float inv2s2 = 1.f / (2.f * sw * sw);
  const float r2max = static_cast<float>(radius * radius) + 0.5f;
  float wx[128], wy[128];
  const int nx = std::min(128, x1 - x0 + 1), ny = std::min(128, y1 - y0 + 1);
  for (int i = 0; i < nx; ++i) {
    const float f = x0 + i - x;
    wx[i] = std::exp(-f * f * inv2s2);
  }
  for (int i = 0; i < ny; ++i) {
    const float f = y0 + i - y;
    wy[i] = std::exp(-f * f * inv2s2);
  }
  float hist[kOriBins + 1] = {0};
  const float bin_scale = kOriBins / kTwoPiF;
  for (int j = 0; j < ny; ++j) {
    const int yy = y0 + j;
    const float fy = yy - y;
    const float* mag = g.mag + static_cast<size_t>(yy) * g.width;
    const float* ang = g.ang + static_cast<size_t>(yy) * g.width;
    for (int i = 0; i < nx; ++i) {
      const int xx = x0 + i;
      const float fx = xx - x;
      if (fx * fx + fy * fy > r2max) continue;
      const float w = wx[i] * wy[j] * mag[xx];
      const float fb = ang[xx] * bin_scale;
      const int b0 = std::min(static_cast<int>(fb), kOriBins - 1);
      const float frac = fb - b0;
      hist[b0] += w - w * frac;
      hist[b0 + 1] += w * frac;
    }
  }
  hist[0] += hist[kOriBins];
  float sm[kOriBins];
  float hmax = 0.f;
  for (int i = 0; i < kOriBins; ++i) {
    auto at = [&](int k) { return hist[(k + kOriBins) % kOriBins]; };
    sm[i] = (at(i - 2) + at(i + 2)) * (1.f / 16.f) + (at(i - 1) + at(i + 1)) * (4.f / 16.f) +
            at(i) * (6.f / 16.f);
    hmax = std::max(hmax, sm[i]);
  }
  if (!(hmax > 0.f)) return 0;
  struct Peak {
    float height, angle;
  };
  Peak peaks[kOriBins];
  int n = 0;
  for (int i = 0; i < kOriBins; ++i) {
    const float l = sm[(i + kOriBins - 1) % kOriBins], c = sm[i], r = sm[(i + 1) % kOriBins];
    if (c > l && c > r && c >= 0.8f * hmax) {
      const float den = l - 2.f * c + r;
      const float d = den != 0.f ? 0.5f * (l - r) / den : 0.f;
      float a = (i + d) * (kTwoPiF / kOriBins);
      if (a < 0.f) a += kTwoPiF;
      if (a >= kTwoPiF) a -= kTwoPiF;
      peaks[n++] = {c, a};
    }
  }
  std::sort(peaks, peaks + n, [](const Peak& a, const Peak& b) { return a.height > b.height; });
  n = std::min(n, max_orientations);
  for (int i = 0; i < n; ++i) angles[i] = peaks[i].angle;
  return n;
}

void FinalizeDescriptor(const float* hist, bool root_sift, uint8_t* out) {
  float v[128];
  float n2 = 0.f;
  for (int i = 0; i < 128; ++i) n2 += hist[i] * hist[i];
  const float clip = 0.2f * std::sqrt(n2);
  n2 = 0.f;
  for (int i = 0; i < 128; ++i) {
    v[i] = std::min(hist[i], clip);
    n2 += v[i] * v[i];
  }
  float scale = n2 > 0.f ? 1.f / std::sqrt(n2) : 0.f;
  for (int i = 0; i < 128; ++i) v[i] *= scale;
  if (root_sift) {
    float n1 = 0.f;
    for (int i = 0; i < 128; ++i) n1 += v[i];
    scale = n1 > 0.f ? 1.f / n1 : 0.f;
    for (int i = 0; i < 128; ++i) v[i] = std::sqrt(v[i] * scale);
  }
  for (int i = 0; i < 128; ++i) {
    out[i] = static_cast<uint8_t>(std::min(255.f, 512.f * v[i] + 0.5f));  // round, v >= 0
  }
}

std::vector<int> SelectSpread(const std::vector<float>& x, const std::vector<float>& y,
                              const std::vector<float>& response, int width, int height,
                              int max_features) {
  const int n = static_cast<int>(x.size());
  std::vector<int> order(n);
  std::iota(order.begin(), order.end(), 0);
  if (max_features <= 0 || n <= max_features) return order;
  // Cells: about 4 points of the budget per cell.
  const double area = std::max(1.0, static_cast<double>(width) * height);
  const double cell = std::max(1.0, std::sqrt(area * 4.0 / max_features));
  const int gx = std::max(1, static_cast<int>(std::ceil(width / cell)));
  const int gy = std::max(1, static_cast<int>(std::ceil(height / cell)));
  const int share = std::max(1, max_features / (gx * gy));
  std::stable_sort(order.begin(), order.end(),
                   [&](int a, int b) { return response[a] > response[b]; });
  std::vector<int> cell_count(static_cast<size_t>(gx) * gy, 0);
  std::vector<int> tier(n);
  for (int i : order) {
    const int cx = std::clamp(static_cast<int>(x[i] / cell), 0, gx - 1);
    const int cy = std::clamp(static_cast<int>(y[i] / cell), 0, gy - 1);
    const int rank = cell_count[static_cast<size_t>(cy) * gx + cx]++;
    tier[i] = rank < share ? 0 : 1;
  }
  std::stable_sort(order.begin(), order.end(), [&](int a, int b) { return tier[a] < tier[b]; });
  order.resize(max_features);
  std::sort(order.begin(), order.end());
  return order;
}

void ApplyBudget(int max_features, FeatureSet* f) {
  const int n = static_cast<int>(f->keypoints.size());
  if (max_features <= 0 || n <= max_features) return;
  std::vector<float> x(n), y(n), r(n);
  for (int i = 0; i < n; ++i) {
    x[i] = f->keypoints[i].x;
    y[i] = f->keypoints[i].y;
    r[i] = f->keypoints[i].response;
  }
  const std::vector<int> keep =
      SelectSpread(x, y, r, f->image_width, f->image_height, max_features);
  std::vector<Keypoint> kps;
  kps.reserve(keep.size());
  FeatureDescriptors d(static_cast<Eigen::Index>(keep.size()), f->descriptors.cols());
  for (size_t i = 0; i < keep.size(); ++i) {
    kps.push_back(f->keypoints[keep[i]]);
    if (f->descriptors.rows() == n)
      d.row(static_cast<Eigen::Index>(i)) = f->descriptors.row(keep[i]);
  }
  f->keypoints = std::move(kps);
  if (f->descriptors.rows() == n) f->descriptors = std::move(d);
}

}  // namespace mvr::features_internal
