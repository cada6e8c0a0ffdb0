#include "features/sift_descriptor.h"

#include <algorithm>
#include <cmath>
#include <numeric>

namespace mvr::features_internal {
namespace {
constexpr float kTwoPiF = 6.28318530717958647692f;
constexpr int kOriBins = kOrientationBins;
}  // namespace

int ComputeOrientations(const Kernels& kernels, const GradientView& g, float x, float y,
                        float sigma, int max_orientations, float* angles) {
  float hist[kOriBins + 1];
  kernels.orientation_hist(g, x, y, sigma, hist);
  hist[0] += hist[kOriBins];
  // The histogram with two bins of wrap-around on either side, smoothed by [1 4 6 4 1] / 16; the
  // smoothed one with one bin of wrap-around on either side.
  float ext[kOriBins + 4];
  for (int i = 0; i < kOriBins; ++i) ext[i + 2] = hist[i];
  ext[0] = hist[kOriBins - 2];
  ext[1] = hist[kOriBins - 1];
  ext[kOriBins + 2] = hist[0];
  ext[kOriBins + 3] = hist[1];
  float sm[kOriBins + 2];
  float hmax = 0.f;
  for (int i = 0; i < kOriBins; ++i) {
    const float* e = ext + i;
    sm[i + 1] = (e[0] + e[4]) * (1.f / 16.f) + (e[1] + e[3]) * (4.f / 16.f) + e[2] * (6.f / 16.f);
    hmax = std::max(hmax, sm[i + 1]);
  }
  if (!(hmax > 0.f)) return 0;
  sm[0] = sm[kOriBins];
  sm[kOriBins + 1] = sm[1];
  struct Peak {
    float height, angle;
  };
  Peak peaks[kOriBins];
  int n = 0;
  const float floor_height = 0.8f * hmax;
  for (int i = 0; i < kOriBins; ++i) {
    const float l = sm[i], c = sm[i + 1], r = sm[i + 2];
    if (c > l && c > r && c >= floor_height) {
      const float den = l - 2.f * c + r;
      const float d = den != 0.f ? 0.5f * (l - r) / den : 0.f;
      float a = (i + d) * (kTwoPiF / kOriBins);
      if (a < 0.f) a += kTwoPiF;
      if (a >= kTwoPiF) a -= kTwoPiF;
      // Insertion by height, highest first (ties keep the order of the bins).
      int j = n++;
      while (j > 0 && peaks[j - 1].height < c) {
        peaks[j] = peaks[j - 1];
        --j;
      }
      peaks[j] = {c, a};
    }
  }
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
  // "Stronger": higher response, ties by lower index. Each cell's `share` strongest points
  // (tier 0) come first, then the strongest of the others up to the budget: selected with
  // partial selections per cell and over the rest, linear in the number of points.
  auto stronger = [&](int a, int b) {
    return response[a] > response[b] || (response[a] == response[b] && a < b);
  };
  const size_t cells = static_cast<size_t>(gx) * gy;
  std::vector<int> cell_of(n), start(cells + 1, 0);
  for (int i = 0; i < n; ++i) {
    const int cx = std::clamp(static_cast<int>(x[i] / cell), 0, gx - 1);
    const int cy = std::clamp(static_cast<int>(y[i] / cell), 0, gy - 1);
    cell_of[i] = cy * gx + cx;
    ++start[cell_of[i] + 1];
  }
  for (size_t c = 0; c < cells; ++c) start[c + 1] += start[c];
  std::vector<int> bucket(n), fill(start.begin(), start.end() - 1);
  for (int i = 0; i < n; ++i) bucket[fill[cell_of[i]]++] = i;
  order.clear();
  std::vector<int> rest;
  for (size_t c = 0; c < cells; ++c) {
    const auto b = bucket.begin() + start[c], e = bucket.begin() + start[c + 1];
    if (e - b > share) {
      std::nth_element(b, b + share, e, stronger);
      order.insert(order.end(), b, b + share);
      rest.insert(rest.end(), b + share, e);
    } else {
      order.insert(order.end(), b, e);
    }
  }
  const size_t budget = static_cast<size_t>(max_features);
  if (order.size() > budget) {  // more cells than the budget (very elongated images)
    std::nth_element(order.begin(), order.begin() + budget, order.end(), stronger);
    order.resize(budget);
  }
  const size_t more = budget - order.size();
  if (rest.size() > more) {
    std::nth_element(rest.begin(), rest.begin() + more, rest.end(), stronger);
    rest.resize(more);
  }
  order.insert(order.end(), rest.begin(), rest.end());
  std::sort(order.begin(), order.end());
  return order;
}

std::vector<int> ApplyBudget(int max_features, FeatureSet* f) {
  const int n = static_cast<int>(f->keypoints.size());
  if (max_features <= 0 || n <= max_features) {
    std::vector<int> all(n);
    std::iota(all.begin(), all.end(), 0);
    return all;
  }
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
  return keep;
}

}  // namespace mvr::features_internal
