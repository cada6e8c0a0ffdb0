#include "mvr/stereo/disparity_filters.h"

#include <emmintrin.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <vector>

#include "mvr/core/parallel.h"

namespace mvr {

namespace {

// Compare-exchange and the 19-exchange median-of-9 network (Paeth's arrangement), on 4 lanes.
inline void Sort2(__m128& a, __m128& b) {
  const __m128 t = _mm_min_ps(a, b);
  b = _mm_max_ps(a, b);
  a = t;
}
inline __m128 Median9(__m128* p) {
  Sort2(p[1], p[2]), Sort2(p[4], p[5]), Sort2(p[7], p[8]);
  Sort2(p[0], p[1]), Sort2(p[3], p[4]), Sort2(p[6], p[7]);
  Sort2(p[1], p[2]), Sort2(p[4], p[5]), Sort2(p[7], p[8]);
  Sort2(p[0], p[3]), Sort2(p[5], p[8]), Sort2(p[4], p[7]);
  Sort2(p[3], p[6]), Sort2(p[1], p[4]), Sort2(p[2], p[5]);
  Sort2(p[4], p[7]), Sort2(p[4], p[2]), Sort2(p[6], p[4]);
  Sort2(p[4], p[2]);
  return p[4];
}
// v where it is a number, c where v is NaN.
inline __m128 OrCentre(__m128 v, __m128 c) {
  const __m128 nan = _mm_cmpunord_ps(v, v);
  return _mm_or_ps(_mm_andnot_ps(nan, v), _mm_and_ps(nan, c));
}

}  // namespace

void MedianFilterDisparity(BitmapF* disparity, int num_threads) {
  MVR_CHECK(disparity->channels == 1);
  const int w = disparity->width, h = disparity->height;
  if (w < 1 || h < 1) return;
  const BitmapF in = *disparity;
  // Invalid neighbours and those outside the image count as the centre's value.
  const std::vector<float> nan_row(w + 2, std::numeric_limits<float>::quiet_NaN());
  ParallelForRange(
      0, h, 16,
      [&](int64_t y0, int64_t y1) {
        std::vector<float> padded(3 * (w + 2));
        for (int64_t yy = y0; yy < y1; ++yy) {
          const int y = static_cast<int>(yy);
          float* rows[3];
          for (int r = 0; r < 3; ++r) {
            rows[r] = padded.data() + r * (w + 2);
            const int sy = y + r - 1;
            if (sy < 0 || sy >= h) {
              std::copy(nan_row.begin(), nan_row.end(), rows[r]);
            } else {
              std::copy(in.Row(sy), in.Row(sy) + w, rows[r] + 1);
              rows[r][0] = rows[r][w + 1] = std::numeric_limits<float>::quiet_NaN();
            }
          }
          float* out = disparity->Row(y);
          for (int x = 0; x < w; x += 4) {
            const int x0 = std::min(x, w - 4);
            if (x0 < 0) {  // narrower than 4 pixels
              for (int i = 0; i < w; ++i) {
                const float c = rows[1][i + 1];
                if (!std::isfinite(c)) continue;
                float v[9];
                int n = 0;
                for (int r = 0; r < 3; ++r)
                  for (int dx = 0; dx < 3; ++dx) {
                    const float u = rows[r][i + dx];
                    v[n++] = std::isnan(u) ? c : u;
                  }
                std::nth_element(v, v + 4, v + 9);
                out[i] = v[4];
              }
              break;
            }
            const __m128 c = _mm_loadu_ps(rows[1] + x0 + 1);
            __m128 p[9];
            for (int r = 0; r < 3; ++r)
              for (int dx = 0; dx < 3; ++dx)
                p[3 * r + dx] = OrCentre(_mm_loadu_ps(rows[r] + x0 + dx), c);
            // The centre stays invalid where it was.
            const __m128 m = Median9(p);
            const __m128 nan = _mm_cmpunord_ps(c, c);
            _mm_storeu_ps(out + x0, _mm_or_ps(_mm_andnot_ps(nan, m), _mm_and_ps(nan, c)));
          }
        }
      },
      num_threads);
}

namespace {

inline int32_t FindRoot(std::vector<int32_t>& parent, int32_t p) {
  while (parent[p] != p) {
    parent[p] = parent[parent[p]];  // path halving
    p = parent[p];
  }
  return p;
}

inline void Union(std::vector<int32_t>& parent, int32_t a, int32_t b) {
  a = FindRoot(parent, a);
  b = FindRoot(parent, b);
  if (a == b) return;
  if (a < b) std::swap(a, b);
  parent[a] = b;  // the smaller index is the root
}

}  // namespace

size_t RemoveSpeckles(BitmapF* disparity, int min_region_size, double max_diff) {
  MVR_CHECK(disparity->channels == 1);
  if (min_region_size <= 1) return 0;
  const int w = disparity->width, h = disparity->height;
  const size_t n = static_cast<size_t>(w) * h;
  MVR_CHECK(n < static_cast<size_t>(std::numeric_limits<int32_t>::max()));
  float* d = disparity->data.data();
  const float diff = static_cast<float>(max_diff);
  // Connected components by union-find: 4-neighbours whose disparities differ by at most diff.
  std::vector<int32_t> parent(n);
  for (int y = 0; y < h; ++y) {
    const int32_t row = y * w;
    for (int x = 0; x < w; ++x) {
      const int32_t p = row + x;
      parent[p] = p;
      const float v = d[p];
      if (!std::isfinite(v)) continue;
      if (x > 0 && std::isfinite(d[p - 1]) && std::abs(d[p - 1] - v) <= diff)
        Union(parent, p, p - 1);
      if (y > 0 && std::isfinite(d[p - w]) && std::abs(d[p - w] - v) <= diff)
        Union(parent, p, p - w);
    }
  }
  std::vector<int32_t> size(n, 0);
  for (size_t p = 0; p < n; ++p) {
    if (std::isfinite(d[p])) ++size[FindRoot(parent, static_cast<int32_t>(p))];
  }
  size_t removed = 0;
  for (size_t p = 0; p < n; ++p) {
    if (std::isfinite(d[p]) &&
        size[parent[p] == static_cast<int32_t>(p) ? p : FindRoot(parent, static_cast<int32_t>(p))] <
            min_region_size) {
      d[p] = std::numeric_limits<float>::quiet_NaN();
      ++removed;
    }
  }
  return removed;
}

size_t FillDisparityHoles(BitmapF* disparity, const BitmapU8* keep_invalid) {
  MVR_CHECK(disparity->channels == 1);
  const int w = disparity->width, h = disparity->height;
  if (keep_invalid) MVR_CHECK(keep_invalid->width == w && keep_invalid->height == h);
  size_t filled = 0;
  for (int y = 0; y < h; ++y) {
    float* d = disparity->Row(y);
    const uint8_t* keep = keep_invalid ? keep_invalid->Row(y) : nullptr;
    int x = 0;
    while (x < w) {
      if (std::isfinite(d[x]) || (keep && keep[x])) {
        ++x;
        continue;
      }
      const int begin = x;
      while (x < w && !std::isfinite(d[x]) && !(keep && keep[x])) ++x;
      // Run [begin, x) of fillable pixels; its neighbours are valid, kept-invalid or outside.
      const bool has_left = begin > 0 && std::isfinite(d[begin - 1]);
      const bool has_right = x < w && std::isfinite(d[x]);
      if (!has_left && !has_right) continue;
      const float value = has_left && has_right ? std::min(d[begin - 1], d[x])
                          : has_left            ? d[begin - 1]
                                                : d[x];
      for (int i = begin; i < x; ++i) d[i] = value;
      filled += x - begin;
    }
  }
  return filled;
}

BitmapU8 FlatRegionMask(const BitmapU8& grey, int radius_x, int radius_y, int threshold,
                        int num_threads) {
  MVR_CHECK(grey.channels == 1);
  const int w = grey.width, h = grey.height;
  // Separable min / max (rows, then columns) in loops the compiler vectorises.
  BitmapU8 row_min(w, h, 1), row_max(w, h, 1);
  ParallelForRange(
      0, h, 32,
      [&](int64_t y0, int64_t y1) {
        std::vector<uint8_t> padded(w + 2 * radius_x);
        for (int64_t y = y0; y < y1; ++y) {
          const uint8_t* g = grey.Row(static_cast<int>(y));
          for (int i = 0; i < w + 2 * radius_x; ++i)
            padded[i] = g[std::clamp(i - radius_x, 0, w - 1)];
          uint8_t* mn = row_min.Row(static_cast<int>(y));
          uint8_t* mx = row_max.Row(static_cast<int>(y));
          std::copy(padded.begin(), padded.begin() + w, mn);
          std::copy(padded.begin(), padded.begin() + w, mx);
          for (int dx = 1; dx <= 2 * radius_x; ++dx) {
            const uint8_t* p = padded.data() + dx;
            for (int x = 0; x < w; ++x) {
              mn[x] = std::min(mn[x], p[x]);
              mx[x] = std::max(mx[x], p[x]);
            }
          }
        }
      },
      num_threads);
  BitmapU8 mask(w, h, 1, 0);
  ParallelForRange(
      0, h, 32,
      [&](int64_t y0, int64_t y1) {
        std::vector<uint8_t> lo(w), hi(w);
        for (int64_t y = y0; y < y1; ++y) {
          std::fill(lo.begin(), lo.end(), 255);
          std::fill(hi.begin(), hi.end(), 0);
          for (int dy = -radius_y; dy <= radius_y; ++dy) {
            const int yy = std::clamp(static_cast<int>(y) + dy, 0, h - 1);
            const uint8_t* mn = row_min.Row(yy);
            const uint8_t* mx = row_max.Row(yy);
            for (int x = 0; x < w; ++x) {
              lo[x] = std::min(lo[x], mn[x]);
              hi[x] = std::max(hi[x], mx[x]);
            }
          }
          uint8_t* m = mask.Row(static_cast<int>(y));
          for (int x = 0; x < w; ++x) m[x] = (hi[x] - lo[x] <= threshold) ? 255 : 0;
        }
      },
      num_threads);
  return mask;
}

}  // namespace mvr
