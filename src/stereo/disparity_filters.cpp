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

size_t RemoveSpeckles(BitmapF* disparity, int min_region_size, double max_diff) {
  MVR_CHECK(disparity->channels == 1);
  if (min_region_size <= 1) return 0;
  const int w = disparity->width, h = disparity->height;
  const size_t n = static_cast<size_t>(w) * h;
  float* d = disparity->data.data();
  std::vector<uint8_t> seen(n, 0);
  std::vector<int> stack, region;
  const float diff = static_cast<float>(max_diff);
  size_t removed = 0;
  for (size_t start = 0; start < n; ++start) {
    if (seen[start] || !std::isfinite(d[start])) continue;
    region.clear();
    stack.clear();
    stack.push_back(static_cast<int>(start));
    seen[start] = 1;
    while (!stack.empty()) {
      const int p = stack.back();
      stack.pop_back();
      region.push_back(p);
      const int x = p % w, y = p / w;
      const float v = d[p];
      auto visit = [&](int q) {
        if (!seen[q] && std::isfinite(d[q]) && std::abs(d[q] - v) <= diff) {
          seen[q] = 1;
          stack.push_back(q);
        }
      };
      if (x > 0) visit(p - 1);
      if (x + 1 < w) visit(p + 1);
      if (y > 0) visit(p - w);
      if (y + 1 < h) visit(p + w);
    }
    if (static_cast<int>(region.size()) < min_region_size) {
      for (int p : region) d[p] = std::numeric_limits<float>::quiet_NaN();
      removed += region.size();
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

namespace {

// lo = min(lo, v), hi = max(hi, v) over n bytes (no aliasing: the compiler vectorises it).
void MinMaxInto(uint8_t* __restrict lo, uint8_t* __restrict hi, const uint8_t* __restrict v,
                int n) {
  for (int i = 0; i < n; ++i) {
    lo[i] = std::min(lo[i], v[i]);
    hi[i] = std::max(hi[i], v[i]);
  }
}
void MinMaxInto2(uint8_t* __restrict lo, uint8_t* __restrict hi, const uint8_t* __restrict vlo,
                 const uint8_t* __restrict vhi, int n) {
  for (int i = 0; i < n; ++i) {
    lo[i] = std::min(lo[i], vlo[i]);
    hi[i] = std::max(hi[i], vhi[i]);
  }
}

}  // namespace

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
          for (int dx = 1; dx <= 2 * radius_x; ++dx) MinMaxInto(mn, mx, padded.data() + dx, w);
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
            MinMaxInto2(lo.data(), hi.data(), row_min.Row(yy), row_max.Row(yy), w);
          }
          uint8_t* m = mask.Row(static_cast<int>(y));
          for (int x = 0; x < w; ++x) m[x] = (hi[x] - lo[x] <= threshold) ? 255 : 0;
        }
      },
      num_threads);
  return mask;
}

}  // namespace mvr
