// Scalar (baseline x86-64) kernels; the reference the AVX2 kernels are tested against.
#include <algorithm>
#include <cmath>

#include "features/kernels.h"
#include "features/sift_descriptor.h"

namespace mvr::features_internal::scalar {
namespace {

constexpr int kHistCopies = 1;
#include "features/descriptor_impl.inc"

void ConvolveRow(const float* in, int n, const float* w, int r, float* out) {
  const int taps = 2 * r + 1;
  for (int x = 0; x < n; ++x) out[x] = 0.f;
  for (int k = 0; k < taps; ++k) {
    const float wk = w[k];
    const float* src = in + k;
    for (int x = 0; x < n; ++x) out[x] += wk * src[x];
  }
}

void ConvolveCols(const float* const* rows, int n, const float* w, int r, float* out) {
  const int taps = 2 * r + 1;
  for (int x = 0; x < n; ++x) out[x] = w[0] * rows[0][x];
  for (int k = 1; k < taps; ++k) {
    const float wk = w[k];
    const float* src = rows[k];
    for (int x = 0; x < n; ++x) out[x] += wk * src[x];
  }
}

void Subtract(const float* a, const float* b, int n, float* out) {
  for (int x = 0; x < n; ++x) out[x] = a[x] - b[x];
}

// atan2 by a minimax polynomial on [0, 1] and octant folding; |error| < 2e-5 rad. In [0, 2 pi).
inline float FastAtan2(float y, float x) {
  const float ax = std::fabs(x), ay = std::fabs(y);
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

void GradientPolar(const float* up, const float* mid, const float* down, int n, float* mag,
                   float* ang) {
  for (int x = 1; x < n - 1; ++x) {
    const float gx = 0.5f * (mid[x + 1] - mid[x - 1]);
    const float gy = 0.5f * (down[x] - up[x]);
    mag[x] = std::sqrt(gx * gx + gy * gy);
    ang[x] = FastAtan2(gy, gx);
  }
}

void StructureProducts(const float* up, const float* mid, const float* down, int n, float* xx,
                       float* yy, float* xy) {
  StructureProductsFrom(up, mid, down, 1, n, xx, yy, xy);
}

void CornerResponse(const float* a, const float* b, const float* c, int n, float k, bool harris,
                    float* out) {
  CornerResponseFrom(a, b, c, 0, n, k, harris, out);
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
      const int b0 = std::min(static_cast<int>(fb), kOrientationBins - 1);
      const float frac = fb - b0;
      hist[b0] += w - w * frac;
      hist[b0 + 1] += w * frac;
    }
  }
}

int LocalMaxRow(const float* up, const float* mid, const float* down, int x0, int x1,
                float threshold, int* out) {
  int count = 0;
  for (int x = x0; x < x1; ++x) {
    if (IsLocalMax(up, mid, down, x, threshold)) out[count++] = x;
  }
  return count;
}

int ExtremaRow(const float* const* rows, int x0, int x1, float threshold, int* out) {
  int count = 0;
  const float* c = rows[4];
  for (int x = x0; x < x1; ++x) {
    const float v = c[x];
    if (v >= threshold) {
      bool is_max = true;
      for (int l = 0; l < 9 && is_max; ++l) {
        const float* row = rows[l];
        for (int dx = -1; dx <= 1; ++dx) {
          if (l == 4 && dx == 0) continue;
          if (!(v > row[x + dx])) {
            is_max = false;
            break;
          }
        }
      }
      if (is_max) out[count++] = x;
    } else if (v <= -threshold) {
      bool is_min = true;
      for (int l = 0; l < 9 && is_min; ++l) {
        const float* row = rows[l];
        for (int dx = -1; dx <= 1; ++dx) {
          if (l == 4 && dx == 0) continue;
          if (!(v < row[x + dx])) {
            is_min = false;
            break;
          }
        }
      }
      if (is_min) out[count++] = x;
    }
  }
  return count;
}

inline void RowSamples(const GradientView& g, int yy, int xs, int xe, const DescriptorContext& k,
                       float* h) {
  const float* mag = g.mag + static_cast<size_t>(yy) * g.width;
  const float* ang = g.ang + static_cast<size_t>(yy) * g.width;
  const float ori_scale = 8.f / kTwoPi;
  for (int xx = xs; xx <= xe; ++xx) {
    const float fx = static_cast<float>(xx) - k.x;
    const float rx = (k.c * fx + k.s * k.fy) * k.inv_bw;
    const float ry = (-k.s * fx + k.c * k.fy) * k.inv_bw;
    const float rb = ry + 1.5f, cb = rx + 1.5f;
    if (!(rb > -1.f && rb < 4.f && cb > -1.f && cb < 4.f)) continue;
    const float w = std::exp(-(rx * rx + ry * ry) * 0.125f) * mag[xx];
    float ob = (k.angle - ang[xx]) * ori_scale;
    if (ob < 0.f) ob += 8.f;
    if (ob < 0.f) ob += 8.f;
    if (ob >= 8.f) ob -= 8.f;
    AccumulateSample(h, rb, cb, ob, w);
  }
}

void DescriptorHist(const GradientView& g, float x, float y, float sigma, float angle,
                    float* hist128) {
  DescriptorHistImpl(g, x, y, sigma, angle, hist128);
}
}  // namespace

const Kernels& GetKernels() {
  static const Kernels k{ConvolveRow,
                         ConvolveCols,
                         Subtract,
                         GradientPolar,
                         ExtremaRow,
                         DescriptorHist,
                         StructureProducts,
                         CornerResponse,
                         LocalMaxRow,
                         OrientationHist,
                         features_internal::FinalizeDescriptor};
  return k;
}

}  // namespace mvr::features_internal::scalar
