// AVX2 + FMA kernels (this file is compiled with -mavx2 -mfma; see AVX2_SOURCES). Called only
// through GetKernels(true) after CpuHasAvx2(). Same results as kernels_scalar.cpp up to float
// rounding (and the exp approximation of the descriptor weights, relative error < 1e-6).
#include <immintrin.h>

#include <algorithm>
#include <cmath>

#include "features/kernels.h"

namespace mvr::features_internal::avx2 {
namespace {

constexpr int kHistCopies = 2;
#include "features/descriptor_impl.inc"

// Symmetric kernels (w[r - k] == w[r + k]): fold the two taps before the multiply.
void ConvolveRow(const float* in, int n, const float* w, int r, float* out) {
  int x = 0;
  const float* c = in + r;
  for (; x + 32 <= n; x += 32) {
    const __m256 wc = _mm256_set1_ps(w[r]);
    __m256 a0 = _mm256_mul_ps(wc, _mm256_loadu_ps(c + x));
    __m256 a1 = _mm256_mul_ps(wc, _mm256_loadu_ps(c + x + 8));
    __m256 a2 = _mm256_mul_ps(wc, _mm256_loadu_ps(c + x + 16));
    __m256 a3 = _mm256_mul_ps(wc, _mm256_loadu_ps(c + x + 24));
    for (int k = 1; k <= r; ++k) {
      const __m256 wk = _mm256_set1_ps(w[r + k]);
      const float* l = c + x - k;
      const float* h = c + x + k;
      a0 = _mm256_fmadd_ps(wk, _mm256_add_ps(_mm256_loadu_ps(l), _mm256_loadu_ps(h)), a0);
      a1 = _mm256_fmadd_ps(wk, _mm256_add_ps(_mm256_loadu_ps(l + 8), _mm256_loadu_ps(h + 8)), a1);
      a2 = _mm256_fmadd_ps(wk, _mm256_add_ps(_mm256_loadu_ps(l + 16), _mm256_loadu_ps(h + 16)), a2);
      a3 = _mm256_fmadd_ps(wk, _mm256_add_ps(_mm256_loadu_ps(l + 24), _mm256_loadu_ps(h + 24)), a3);
    }
    _mm256_storeu_ps(out + x, a0);
    _mm256_storeu_ps(out + x + 8, a1);
    _mm256_storeu_ps(out + x + 16, a2);
    _mm256_storeu_ps(out + x + 24, a3);
  }
  for (; x + 8 <= n; x += 8) {
    __m256 a0 = _mm256_mul_ps(_mm256_set1_ps(w[r]), _mm256_loadu_ps(c + x));
    for (int k = 1; k <= r; ++k) {
      a0 = _mm256_fmadd_ps(_mm256_set1_ps(w[r + k]),
                           _mm256_add_ps(_mm256_loadu_ps(c + x - k), _mm256_loadu_ps(c + x + k)),
                           a0);
    }
    _mm256_storeu_ps(out + x, a0);
  }
  for (; x < n; ++x) {
    float s = w[r] * c[x];
    for (int k = 1; k <= r; ++k) s += w[r + k] * (c[x - k] + c[x + k]);
    out[x] = s;
  }
}

void ConvolveCols(const float* const* rows, int n, const float* w, int r, float* out) {
  int x = 0;
  const float* c = rows[r];
  for (; x + 32 <= n; x += 32) {
    const __m256 wc = _mm256_set1_ps(w[r]);
    __m256 a0 = _mm256_mul_ps(wc, _mm256_loadu_ps(c + x));
    __m256 a1 = _mm256_mul_ps(wc, _mm256_loadu_ps(c + x + 8));
    __m256 a2 = _mm256_mul_ps(wc, _mm256_loadu_ps(c + x + 16));
    __m256 a3 = _mm256_mul_ps(wc, _mm256_loadu_ps(c + x + 24));
    for (int k = 1; k <= r; ++k) {
      const __m256 wk = _mm256_set1_ps(w[r + k]);
      const float* l = rows[r - k] + x;
      const float* h = rows[r + k] + x;
      a0 = _mm256_fmadd_ps(wk, _mm256_add_ps(_mm256_loadu_ps(l), _mm256_loadu_ps(h)), a0);
      a1 = _mm256_fmadd_ps(wk, _mm256_add_ps(_mm256_loadu_ps(l + 8), _mm256_loadu_ps(h + 8)), a1);
      a2 = _mm256_fmadd_ps(wk, _mm256_add_ps(_mm256_loadu_ps(l + 16), _mm256_loadu_ps(h + 16)), a2);
      a3 = _mm256_fmadd_ps(wk, _mm256_add_ps(_mm256_loadu_ps(l + 24), _mm256_loadu_ps(h + 24)), a3);
    }
    _mm256_storeu_ps(out + x, a0);
    _mm256_storeu_ps(out + x + 8, a1);
    _mm256_storeu_ps(out + x + 16, a2);
    _mm256_storeu_ps(out + x + 24, a3);
  }
  for (; x + 8 <= n; x += 8) {
    __m256 a0 = _mm256_mul_ps(_mm256_set1_ps(w[r]), _mm256_loadu_ps(c + x));
    for (int k = 1; k <= r; ++k) {
      a0 = _mm256_fmadd_ps(
          _mm256_set1_ps(w[r + k]),
          _mm256_add_ps(_mm256_loadu_ps(rows[r - k] + x), _mm256_loadu_ps(rows[r + k] + x)), a0);
    }
    _mm256_storeu_ps(out + x, a0);
  }
  for (; x < n; ++x) {
    float s = w[r] * c[x];
    for (int k = 1; k <= r; ++k) s += w[r + k] * (rows[r - k][x] + rows[r + k][x]);
    out[x] = s;
  }
}

void Subtract(const float* a, const float* b, int n, float* out) {
  int x = 0;
  for (; x + 8 <= n; x += 8) {
    _mm256_storeu_ps(out + x, _mm256_sub_ps(_mm256_loadu_ps(a + x), _mm256_loadu_ps(b + x)));
  }
  for (; x < n; ++x) out[x] = a[x] - b[x];
}

inline __m256 Abs(__m256 v) {
  return _mm256_andnot_ps(_mm256_set1_ps(-0.f), v);
}

// atan2(y, x) in [0, 2 pi), the same polynomial as the scalar kernel.
inline __m256 FastAtan2(__m256 y, __m256 x) {
  const __m256 ax = Abs(x), ay = Abs(y);
  const __m256 mx = _mm256_max_ps(ax, ay), mn = _mm256_min_ps(ax, ay);
  // mn / mx by the reciprocal estimate and one Newton step (relative error ~1e-7).
  const __m256 den = _mm256_add_ps(mx, _mm256_set1_ps(1e-30f));
  __m256 inv = _mm256_rcp_ps(den);
  inv = _mm256_mul_ps(inv, _mm256_fnmadd_ps(den, inv, _mm256_set1_ps(2.f)));
  const __m256 a = _mm256_mul_ps(mn, inv);
  const __m256 s = _mm256_mul_ps(a, a);
  __m256 p = _mm256_fmadd_ps(_mm256_set1_ps(-0.0464964749f), s, _mm256_set1_ps(0.15931422f));
  p = _mm256_fmsub_ps(p, s, _mm256_set1_ps(0.327622764f));
  __m256 r = _mm256_fmadd_ps(_mm256_mul_ps(p, s), a, a);
  r = _mm256_blendv_ps(r, _mm256_sub_ps(_mm256_set1_ps(1.57079637f), r),
                       _mm256_cmp_ps(ay, ax, _CMP_GT_OQ));
  r = _mm256_blendv_ps(r, _mm256_sub_ps(_mm256_set1_ps(3.14159274f), r),
                       _mm256_cmp_ps(x, _mm256_setzero_ps(), _CMP_LT_OQ));
  r = _mm256_blendv_ps(r, _mm256_sub_ps(_mm256_set1_ps(kTwoPi), r),
                       _mm256_cmp_ps(y, _mm256_setzero_ps(), _CMP_LT_OQ));
  const __m256 two_pi = _mm256_set1_ps(kTwoPi);
  r = _mm256_blendv_ps(r, _mm256_sub_ps(r, two_pi), _mm256_cmp_ps(r, two_pi, _CMP_GE_OQ));
  return r;
}

inline float FastAtan2Scalar(float y, float x) {
  const float ax = fabsf(x), ay = fabsf(y);
  const float mx = ax > ay ? ax : ay, mn = ax > ay ? ay : ax;
  const float a = mn / (mx + 1e-30f);
  const float s = a * a;
  float r = ((-0.0464964749f * s + 0.15931422f) * s - 0.327622764f) * s * a + a;
  if (ay > ax) r = 1.57079637f - r;
  if (x < 0) r = 3.14159274f - r;
  if (y < 0) r = kTwoPi - r;
  if (r >= kTwoPi) r -= kTwoPi;
  return r;
}

// Central differences of 8 pixels from x on: gx = (mid[x+1] - mid[x-1]) / 2, gy = (down - up) / 2.
inline void CentralGradient(const float* up, const float* mid, const float* down, int x, __m256* gx,
                            __m256* gy) {
  const __m256 half = _mm256_set1_ps(0.5f);
  *gx = _mm256_mul_ps(half,
                      _mm256_sub_ps(_mm256_loadu_ps(mid + x + 1), _mm256_loadu_ps(mid + x - 1)));
  *gy = _mm256_mul_ps(half, _mm256_sub_ps(_mm256_loadu_ps(down + x), _mm256_loadu_ps(up + x)));
}

void GradientPolar(const float* up, const float* mid, const float* down, int n, float* mag,
                   float* ang) {
  int x = 1;
  for (; x + 8 <= n - 1; x += 8) {
    __m256 gx, gy;
    CentralGradient(up, mid, down, x, &gx, &gy);
    _mm256_storeu_ps(mag + x, _mm256_sqrt_ps(_mm256_fmadd_ps(gx, gx, _mm256_mul_ps(gy, gy))));
    _mm256_storeu_ps(ang + x, FastAtan2(gy, gx));
  }
  for (; x < n - 1; ++x) {
    const float gx = 0.5f * (mid[x + 1] - mid[x - 1]);
    const float gy = 0.5f * (down[x] - up[x]);
    mag[x] = sqrtf(gx * gx + gy * gy);
    ang[x] = FastAtan2Scalar(gy, gx);
  }
}

void StructureProducts(const float* up, const float* mid, const float* down, int n, float* xx,
                       float* yy, float* xy) {
  int x = 1;
  for (; x + 8 <= n - 1; x += 8) {
    __m256 gx, gy;
    CentralGradient(up, mid, down, x, &gx, &gy);
    _mm256_storeu_ps(xx + x, _mm256_mul_ps(gx, gx));
    _mm256_storeu_ps(yy + x, _mm256_mul_ps(gy, gy));
    _mm256_storeu_ps(xy + x, _mm256_mul_ps(gx, gy));
  }
  StructureProductsFrom(up, mid, down, x, n, xx, yy, xy);  // the tail and the zero borders
}

void CornerResponse(const float* a, const float* b, const float* c, int n, float k, bool harris,
                    float* out) {
  int x = 0;
  const __m256 vk = _mm256_set1_ps(k), half = _mm256_set1_ps(0.5f), four = _mm256_set1_ps(4.f);
  for (; x + 8 <= n; x += 8) {
    const __m256 va = _mm256_loadu_ps(a + x), vb = _mm256_loadu_ps(b + x),
                 vc = _mm256_loadu_ps(c + x);
    const __m256 tr = _mm256_add_ps(va, vb);
    __m256 r;
    if (harris) {
      r = _mm256_fmsub_ps(va, vb, _mm256_mul_ps(vc, vc));
      r = _mm256_fnmadd_ps(_mm256_mul_ps(vk, tr), tr, r);
    } else {
      const __m256 d = _mm256_sub_ps(va, vb);
      const __m256 disc = _mm256_fmadd_ps(d, d, _mm256_mul_ps(four, _mm256_mul_ps(vc, vc)));
      r = _mm256_mul_ps(half, _mm256_sub_ps(tr, _mm256_sqrt_ps(disc)));
    }
    _mm256_storeu_ps(out + x, r);
  }
  CornerResponseFrom(a, b, c, x, n, k, harris, out);
}

inline __m256 Max3(const float* p) {
  return _mm256_max_ps(_mm256_max_ps(_mm256_loadu_ps(p - 1), _mm256_loadu_ps(p)),
                       _mm256_loadu_ps(p + 1));
}
inline __m256 Min3(const float* p) {
  return _mm256_min_ps(_mm256_min_ps(_mm256_loadu_ps(p - 1), _mm256_loadu_ps(p)),
                       _mm256_loadu_ps(p + 1));
}

void OrientationHist(const GradientView& g, float x, float y, float sigma, float* hist) {
  for (int i = 0; i <= kOrientationBins; ++i) hist[i] = 0.f;
  OrientationWindow win;
  if (!win.Init(g, x, y, sigma)) return;
  const int x0 = win.x0, y0 = win.y0, nx = win.nx, ny = win.ny;
  const float r2max = win.r2max;
  const float* wx = win.wx;
  const float* wy = win.wy;
  const float bin_scale = kOrientationBins / kTwoPi;
  const __m256 lane = _mm256_setr_ps(0, 1, 2, 3, 4, 5, 6, 7);
  const __m256 vr2 = _mm256_set1_ps(r2max), vscale = _mm256_set1_ps(bin_scale);
  const __m256i last = _mm256_set1_epi32(kOrientationBins - 1);
  alignas(32) float lo_a[8], hi_a[8];
  alignas(32) int bin_a[8];
  for (int j = 0; j < ny; ++j) {
    const int yy = y0 + j;
    const float fy = yy - y;
    const float* mag = g.mag + static_cast<size_t>(yy) * g.width;
    const float* ang = g.ang + static_cast<size_t>(yy) * g.width;
    const __m256 fy2 = _mm256_set1_ps(fy * fy), wyj = _mm256_set1_ps(wy[j]);
    for (int i = 0; i < nx; i += 8) {
      const int xx = x0 + i;
      const __m256 fx = _mm256_add_ps(_mm256_set1_ps(static_cast<float>(xx) - x), lane);
      __m256 inside = _mm256_cmp_ps(_mm256_fmadd_ps(fx, fx, fy2), vr2, _CMP_LE_OQ);
      if (nx - i < 8) {
        inside = _mm256_and_ps(
            inside, _mm256_cmp_ps(lane, _mm256_set1_ps(static_cast<float>(nx - i)), _CMP_LT_OQ));
      }
      int mask = _mm256_movemask_ps(inside);
      if (mask == 0) continue;
      // Loads past the window stay inside the row (x1 <= width - 2; masked lanes are not used).
      const __m256 w =
          _mm256_mul_ps(_mm256_mul_ps(_mm256_load_ps(wx + i), wyj), _mm256_loadu_ps(mag + xx));
      const __m256 fb = _mm256_mul_ps(_mm256_loadu_ps(ang + xx), vscale);
      const __m256i b0 = _mm256_min_epi32(_mm256_cvttps_epi32(fb), last);
      const __m256 frac = _mm256_sub_ps(fb, _mm256_cvtepi32_ps(b0));
      const __m256 hi = _mm256_mul_ps(w, frac);
      _mm256_store_ps(lo_a, _mm256_sub_ps(w, hi));
      _mm256_store_ps(hi_a, hi);
      _mm256_store_si256(reinterpret_cast<__m256i*>(bin_a), b0);
      while (mask) {
        const int b = __builtin_ctz(mask);
        mask &= mask - 1;
        hist[bin_a[b]] += lo_a[b];
        hist[bin_a[b] + 1] += hi_a[b];
      }
    }
  }
}

// FinalizeDescriptor on 16 vectors (sums in a different order than the scalar loop: equal up
// to float rounding).
inline float HorizontalSum(__m256 v) {
  const __m128 s = _mm_add_ps(_mm256_castps256_ps128(v), _mm256_extractf128_ps(v, 1));
  const __m128 t = _mm_add_ps(s, _mm_movehl_ps(s, s));
  return _mm_cvtss_f32(_mm_add_ss(t, _mm_shuffle_ps(t, t, 1)));
}

inline float SumOfSquares(const __m256* v) {
  __m256 a = _mm256_mul_ps(v[0], v[0]), b = _mm256_mul_ps(v[1], v[1]);
  for (int i = 2; i < 16; i += 2) {
    a = _mm256_fmadd_ps(v[i], v[i], a);
    b = _mm256_fmadd_ps(v[i + 1], v[i + 1], b);
  }
  return HorizontalSum(_mm256_add_ps(a, b));
}

void FinalizeDescriptorVec(const float* hist, bool root_sift, uint8_t* out) {
  __m256 v[16];
  for (int i = 0; i < 16; ++i) v[i] = _mm256_loadu_ps(hist + 8 * i);
  const __m256 clip = _mm256_set1_ps(0.2f * sqrtf(SumOfSquares(v)));
  for (int i = 0; i < 16; ++i) v[i] = _mm256_min_ps(v[i], clip);
  const float n2 = SumOfSquares(v);
  __m256 scale = _mm256_set1_ps(n2 > 0.f ? 1.f / sqrtf(n2) : 0.f);
  for (int i = 0; i < 16; ++i) v[i] = _mm256_mul_ps(v[i], scale);
  if (root_sift) {
    __m256 a = v[0];
    for (int i = 1; i < 16; ++i) a = _mm256_add_ps(a, v[i]);
    const float n1 = HorizontalSum(a);
    scale = _mm256_set1_ps(n1 > 0.f ? 1.f / n1 : 0.f);
    for (int i = 0; i < 16; ++i) v[i] = _mm256_sqrt_ps(_mm256_mul_ps(v[i], scale));
  }
  const __m256 k512 = _mm256_set1_ps(512.f), half = _mm256_set1_ps(0.5f),
               max = _mm256_set1_ps(255.f);
  const __m256i order = _mm256_setr_epi32(0, 4, 1, 5, 2, 6, 3, 7);
  for (int g = 0; g < 4; ++g) {
    __m256i q[4];
    for (int j = 0; j < 4; ++j) {
      q[j] = _mm256_cvttps_epi32(_mm256_min_ps(max, _mm256_fmadd_ps(k512, v[4 * g + j], half)));
    }
    const __m256i p =
        _mm256_packus_epi16(_mm256_packs_epi32(q[0], q[1]), _mm256_packs_epi32(q[2], q[3]));
    _mm256_storeu_si256(reinterpret_cast<__m256i*>(out + 32 * g),
                        _mm256_permutevar8x32_epi32(p, order));
  }
}

int LocalMaxRow(const float* up, const float* mid, const float* down, int x0, int x1,
                float threshold, int* out) {
  int count = 0;
  int x = x0;
  const __m256 thr = _mm256_set1_ps(threshold);
  for (; x + 8 <= x1; x += 8) {
    const __m256 v = _mm256_loadu_ps(mid + x);
    const __m256 above = _mm256_cmp_ps(v, thr, _CMP_GE_OQ);
    if (_mm256_movemask_ps(above) == 0) continue;
    // Strictly above what comes before in scan order, at least what comes after.
    const __m256 before = _mm256_max_ps(_mm256_loadu_ps(mid + x - 1), Max3(up + x));
    const __m256 after = _mm256_max_ps(_mm256_loadu_ps(mid + x + 1), Max3(down + x));
    const __m256 ok = _mm256_and_ps(_mm256_and_ps(above, _mm256_cmp_ps(v, before, _CMP_GT_OQ)),
                                    _mm256_cmp_ps(v, after, _CMP_GE_OQ));
    int mask = _mm256_movemask_ps(ok);
    while (mask) {
      out[count++] = x + __builtin_ctz(mask);
      mask &= mask - 1;
    }
  }
  for (; x < x1; ++x) {
    if (IsLocalMax(up, mid, down, x, threshold)) out[count++] = x;
  }
  return count;
}

bool IsExtremumScalar(const float* const* rows, int x, float threshold) {
  const float v = rows[4][x];
  if (v >= threshold) {
    for (int l = 0; l < 9; ++l) {
      for (int dx = -1; dx <= 1; ++dx) {
        if (l == 4 && dx == 0) continue;
        if (!(v > rows[l][x + dx])) return false;
      }
    }
    return true;
  }
  if (v <= -threshold) {
    for (int l = 0; l < 9; ++l) {
      for (int dx = -1; dx <= 1; ++dx) {
        if (l == 4 && dx == 0) continue;
        if (!(v < rows[l][x + dx])) return false;
      }
    }
    return true;
  }
  return false;
}

int ExtremaRow(const float* const* rows, int x0, int x1, float threshold, int* out) {
  int count = 0;
  int x = x0;
  const __m256 thr = _mm256_set1_ps(threshold);
  const __m256 nthr = _mm256_set1_ps(-threshold);
  const float* c = rows[4];
  for (; x + 8 <= x1; x += 8) {
    const __m256 v = _mm256_loadu_ps(c + x);
    const __m256 hi = _mm256_cmp_ps(v, thr, _CMP_GE_OQ);
    const __m256 lo = _mm256_cmp_ps(v, nthr, _CMP_LE_OQ);
    const int any_hi = _mm256_movemask_ps(hi), any_lo = _mm256_movemask_ps(lo);
    if ((any_hi | any_lo) == 0) continue;
    int mask = 0;
    if (any_hi) {
      __m256 m = _mm256_max_ps(_mm256_loadu_ps(c + x - 1), _mm256_loadu_ps(c + x + 1));
      for (int l = 0; l < 9; ++l) {
        if (l != 4) m = _mm256_max_ps(m, Max3(rows[l] + x));
      }
      mask |= _mm256_movemask_ps(_mm256_and_ps(hi, _mm256_cmp_ps(v, m, _CMP_GT_OQ)));
    }
    if (any_lo) {
      __m256 m = _mm256_min_ps(_mm256_loadu_ps(c + x - 1), _mm256_loadu_ps(c + x + 1));
      for (int l = 0; l < 9; ++l) {
        if (l != 4) m = _mm256_min_ps(m, Min3(rows[l] + x));
      }
      mask |= _mm256_movemask_ps(_mm256_and_ps(lo, _mm256_cmp_ps(v, m, _CMP_LT_OQ)));
    }
    while (mask) {
      const int b = __builtin_ctz(mask);
      out[count++] = x + b;
      mask &= mask - 1;
    }
  }
  for (; x < x1; ++x) {
    if (IsExtremumScalar(rows, x, threshold)) out[count++] = x;
  }
  return count;
}

// exp(x) for x in [-87, 0]: 2^x' by exponent bits times a degree-5 polynomial of the fraction.
inline __m256 FastExp(__m256 x) {
  x = _mm256_max_ps(x, _mm256_set1_ps(-87.f));
  const __m256 t = _mm256_mul_ps(x, _mm256_set1_ps(1.44269504f));
  const __m256 fi = _mm256_floor_ps(t);
  const __m256 f = _mm256_sub_ps(t, fi);
  __m256 p = _mm256_set1_ps(1.8775767e-3f);
  p = _mm256_fmadd_ps(p, f, _mm256_set1_ps(8.9893397e-3f));
  p = _mm256_fmadd_ps(p, f, _mm256_set1_ps(5.5826318e-2f));
  p = _mm256_fmadd_ps(p, f, _mm256_set1_ps(2.4015361e-1f));
  p = _mm256_fmadd_ps(p, f, _mm256_set1_ps(6.9315308e-1f));
  p = _mm256_fmadd_ps(p, f, _mm256_set1_ps(1.0f));
  const __m256i e = _mm256_slli_epi32(_mm256_cvtps_epi32(fi), 23);
  return _mm256_castsi256_ps(_mm256_add_epi32(_mm256_castps_si256(p), e));
}

}  // namespace

namespace {

// kBinSpread[o]: the permutation putting lane 0 of a vector at bin o, lane 1 at bin (o + 1) % 8
// and lane 2 (zero) everywhere else.
alignas(32) constexpr int kBinSpread[8][8] = {{0, 1, 2, 2, 2, 2, 2, 2}, {2, 0, 1, 2, 2, 2, 2, 2},
                                              {2, 2, 0, 1, 2, 2, 2, 2}, {2, 2, 2, 0, 1, 2, 2, 2},
                                              {2, 2, 2, 2, 0, 1, 2, 2}, {2, 2, 2, 2, 2, 0, 1, 2},
                                              {2, 2, 2, 2, 2, 2, 0, 1}, {1, 2, 2, 2, 2, 2, 2, 0}};

inline void RowSamples(const GradientView& g, int yy, int xs, int xe, const DescriptorContext& k,
                       float* h) {
  const float* mag = g.mag + static_cast<size_t>(yy) * g.width;
  const float* ang = g.ang + static_cast<size_t>(yy) * g.width;
  const __m256 lane = _mm256_setr_ps(0, 1, 2, 3, 4, 5, 6, 7);
  const __m256 vc = _mm256_set1_ps(k.c * k.inv_bw), vs = _mm256_set1_ps(k.s * k.inv_bw);
  const __m256 sfy = _mm256_set1_ps(k.s * k.fy * k.inv_bw),
               cfy = _mm256_set1_ps(k.c * k.fy * k.inv_bw);
  const __m256 off = _mm256_set1_ps(1.5f), lo = _mm256_set1_ps(-1.f), hi = _mm256_set1_ps(4.f);
  const __m256 ori_scale = _mm256_set1_ps(8.f / kTwoPi), eight = _mm256_set1_ps(8.f);
  const __m256 angle = _mm256_set1_ps(k.angle);
  for (int xx = xs; xx <= xe; xx += 8) {
    const __m256 fx = _mm256_add_ps(_mm256_set1_ps(static_cast<float>(xx) - k.x), lane);
    const __m256 rx = _mm256_fmadd_ps(vc, fx, sfy);
    const __m256 ry = _mm256_fnmadd_ps(vs, fx, cfy);
    const __m256 rb = _mm256_add_ps(ry, off), cb = _mm256_add_ps(rx, off);
    __m256 valid =
        _mm256_and_ps(_mm256_cmp_ps(rb, lo, _CMP_GT_OQ), _mm256_cmp_ps(rb, hi, _CMP_LT_OQ));
    valid = _mm256_and_ps(valid, _mm256_cmp_ps(cb, lo, _CMP_GT_OQ));
    valid = _mm256_and_ps(valid, _mm256_cmp_ps(cb, hi, _CMP_LT_OQ));
    const int remaining = xe - xx + 1;
    if (remaining < 8) {
      const __m256i idx = _mm256_setr_epi32(0, 1, 2, 3, 4, 5, 6, 7);
      valid = _mm256_and_ps(
          valid, _mm256_castsi256_ps(_mm256_cmpgt_epi32(_mm256_set1_epi32(remaining), idx)));
    }
    int mask = _mm256_movemask_ps(valid);
    if (mask == 0) continue;
    const __m256 r2 = _mm256_fmadd_ps(rx, rx, _mm256_mul_ps(ry, ry));
    const __m256 wexp = FastExp(_mm256_mul_ps(r2, _mm256_set1_ps(-0.125f)));
    // Loads past xe stay inside the image buffer (xe <= width - 2 and yy <= height - 2).
    const __m256 w = _mm256_and_ps(valid, _mm256_mul_ps(wexp, _mm256_loadu_ps(mag + xx)));
    __m256 ob = _mm256_mul_ps(_mm256_sub_ps(angle, _mm256_loadu_ps(ang + xx)), ori_scale);
    ob =
        _mm256_add_ps(ob, _mm256_and_ps(eight, _mm256_cmp_ps(ob, _mm256_setzero_ps(), _CMP_LT_OQ)));
    ob =
        _mm256_add_ps(ob, _mm256_and_ps(eight, _mm256_cmp_ps(ob, _mm256_setzero_ps(), _CMP_LT_OQ)));
    ob = _mm256_sub_ps(ob, _mm256_and_ps(eight, _mm256_cmp_ps(ob, eight, _CMP_GE_OQ)));
    // Everything but the adds for the 8 lanes at once: the cell (r0, c0) in [-1, 3] (rb, cb in
    // (-1, 4)), the bilinear cell weights, the orientation bin o0 and the two bin weights.
    const __m256 three = _mm256_set1_ps(3.f), one = _mm256_set1_ps(1.f);
    const __m256 r0 = _mm256_min_ps(_mm256_floor_ps(rb), three);
    const __m256 c0 = _mm256_min_ps(_mm256_floor_ps(cb), three);
    const __m256 fr = _mm256_sub_ps(rb, r0), fc = _mm256_sub_ps(cb, c0);
    const __m256 o0 = _mm256_floor_ps(ob);
    const __m256 fo = _mm256_sub_ps(ob, o0);
    const __m256 wb = _mm256_mul_ps(w, fo);
    const __m256 w1 = _mm256_mul_ps(fr, fc),
                 w0 = _mm256_sub_ps(fc, w1);                      // (r0+1, c0+1), (r0, c0+1)
    const __m256 w2 = _mm256_sub_ps(fr, w1);                      // (r0+1, c0)
    const __m256 w3 = _mm256_sub_ps(_mm256_sub_ps(one, fr), w0);  // (r0, c0)
    const __m256i base = _mm256_slli_epi32(
        _mm256_cvtps_epi32(_mm256_fmadd_ps(_mm256_add_ps(r0, one), _mm256_set1_ps(kHistCells),
                                           _mm256_add_ps(c0, one))),
        3);
    alignas(32) float wa_a[8], wb_a[8], w00[8], w01[8], w10[8], w11[8];
    alignas(32) int base_a[8], o_a[8];
    _mm256_store_ps(wa_a, _mm256_sub_ps(w, wb));
    _mm256_store_ps(wb_a, wb);
    _mm256_store_ps(w00, w3);
    _mm256_store_ps(w01, w0);
    _mm256_store_ps(w10, w2);
    _mm256_store_ps(w11, w1);
    _mm256_store_si256(reinterpret_cast<__m256i*>(base_a), base);
    _mm256_store_si256(reinterpret_cast<__m256i*>(o_a),
                       _mm256_and_si256(_mm256_cvtps_epi32(o0), _mm256_set1_epi32(7)));
    while (mask) {
      const int b = __builtin_ctz(mask);
      mask &= mask - 1;
      // The 8 bins of the sample: wa at o0, wb at o0 + 1 (circularly), zero elsewhere.
      const __m256 pair =
          _mm256_zextps128_ps256(_mm_unpacklo_ps(_mm_load_ss(wa_a + b), _mm_load_ss(wb_a + b)));
      const __m256 v = _mm256_permutevar8x32_ps(
          pair, _mm256_load_si256(reinterpret_cast<const __m256i*>(kBinSpread[o_a[b]])));
      float* p = h + (b & (kHistCopies - 1)) * kHistSize + base_a[b];
      float* q = p + kHistCells * 8;
      _mm256_storeu_ps(p, _mm256_fmadd_ps(v, _mm256_broadcast_ss(w00 + b), _mm256_loadu_ps(p)));
      _mm256_storeu_ps(p + 8,
                       _mm256_fmadd_ps(v, _mm256_broadcast_ss(w01 + b), _mm256_loadu_ps(p + 8)));
      _mm256_storeu_ps(q, _mm256_fmadd_ps(v, _mm256_broadcast_ss(w10 + b), _mm256_loadu_ps(q)));
      _mm256_storeu_ps(q + 8,
                       _mm256_fmadd_ps(v, _mm256_broadcast_ss(w11 + b), _mm256_loadu_ps(q + 8)));
    }
  }
}

void DescriptorHist(const GradientView& g, float x, float y, float sigma, float angle,
                    float* hist128) {
  DescriptorHistImpl(g, x, y, sigma, angle, hist128);
}

}  // namespace

const Kernels& GetKernels() {
  static const Kernels k{ConvolveRow,       ConvolveCols,         Subtract,
                         GradientPolar,     ExtremaRow,           DescriptorHist,
                         StructureProducts, CornerResponse,       LocalMaxRow,
                         OrientationHist,   FinalizeDescriptorVec};
  return k;
}

}  // namespace mvr::features_internal::avx2
