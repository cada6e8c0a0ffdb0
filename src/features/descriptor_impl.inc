// Shared by kernels_scalar.cpp and kernels_avx2.cpp, included inside each one's namespace (so
// each gets its own copy, compiled with its own flags). Not a header: include only there. Holds
// the descriptor's sampling, the orientation histogram's window and the scalar forms of the
// Harris kernels (the whole scalar kernel, and the tail of a row in the AVX2 one).
//
// The SIFT descriptor's sampling: every pixel whose centre falls inside the keypoint's rotated
// 5x5-cell square (4x4 cells plus half a cell of interpolation support on each side) adds its
// Gaussian-weighted gradient magnitude to the two nearest orientation bins of the four nearest
// cells (trilinear interpolation). Cells are 3 sigma wide; the Gaussian has a sigma of 2 cells.
//
// The includer defines kHistCopies: RowSamples may spread the samples over that many copies of
// the histogram (neighbouring samples add to the same cells; in different copies those adds do
// not wait for each other's stores), which are summed at the end.

constexpr float kTwoPi = 6.28318530717958647692f;
constexpr int kHistCells = 6;  // 4 cells + one of padding on each side
constexpr int kHistSize = kHistCells * kHistCells * 8;

// Adds one sample at cell coordinates (rb, cb) in (-1, 4), orientation bin ob in [0, 8].
inline void AccumulateSample(float* h, float rb, float cb, float ob, float w) {
  // floor for rb > -1; the clamp guards rb + 1 rounding up to 5 for rb just below 4.
  int r0 = static_cast<int>(rb + 1.f) - 1;
  int c0 = static_cast<int>(cb + 1.f) - 1;
  r0 = r0 > 3 ? 3 : r0;
  c0 = c0 > 3 ? 3 : c0;
  const int ob_int = static_cast<int>(ob);
  const float fr = rb - r0, fc = cb - c0, fo = ob - ob_int;
  const int o0 = ob_int & 7, o1 = (ob_int + 1) & 7;
  const float w1 = w * fr, w0 = w - w1;
  const float w11 = w1 * fc, w10 = w1 - w11, w01 = w0 * fc, w00 = w0 - w01;
  float* p = h + ((r0 + 1) * kHistCells + (c0 + 1)) * 8;
  p[o0] += w00 - w00 * fo;
  p[o1] += w00 * fo;
  p[8 + o0] += w01 - w01 * fo;
  p[8 + o1] += w01 * fo;
  p[kHistCells * 8 + o0] += w10 - w10 * fo;
  p[kHistCells * 8 + o1] += w10 * fo;
  p[kHistCells * 8 + 8 + o0] += w11 - w11 * fo;
  p[kHistCells * 8 + 8 + o1] += w11 * fo;
}

// Narrows [*lo, *hi] to the fx with |a * fx + b| < half.
inline void NarrowInterval(float a, float b, float half, float* lo, float* hi) {
  if (a > 1e-6f || a < -1e-6f) {
    float l = (-half - b) / a, u = (half - b) / a;
    if (l > u) {
      const float t = l;
      l = u;
      u = t;
    }
    if (l > *lo) *lo = l;
    if (u < *hi) *hi = u;
  } else if (!(b < half && b > -half)) {
    *lo = 1.f;
    *hi = -1.f;
  }
}

// RowSamples(g, yy, xs, xe, ctx, h) must be defined before this file is included.
struct DescriptorContext {
  float x, y;      // keypoint
  float fy;        // yy - y of the current row
  float c, s;      // cos, sin of the orientation
  float inv_bw;    // 1 / cell width
  float angle;     // orientation
};

inline void RowSamples(const GradientView& g, int yy, int xs, int xe, const DescriptorContext& k,
                       float* h);

inline void DescriptorHistImpl(const GradientView& g, float x, float y, float sigma, float angle,
                               float* out) {
  alignas(32) float h[kHistCopies * kHistSize];
  for (int i = 0; i < kHistCopies * kHistSize; ++i) h[i] = 0.f;
  DescriptorContext k;
  k.x = x;
  k.y = y;
  k.c = cosf(angle);
  k.s = sinf(angle);
  const float bw = 3.f * sigma;
  k.inv_bw = 1.f / bw;
  k.angle = angle;
  const float half = 2.5f * bw;
  const float ac = k.c < 0 ? -k.c : k.c, as = k.s < 0 ? -k.s : k.s;
  const int radius = static_cast<int>(half * (ac + as)) + 1;
  const int iy = static_cast<int>(y);
  int y0 = iy - radius, y1 = iy + radius;
  if (y0 < 1) y0 = 1;
  if (y1 > g.height - 2) y1 = g.height - 2;
  for (int yy = y0; yy <= y1; ++yy) {
    k.fy = static_cast<float>(yy) - y;
    float lo = -static_cast<float>(radius) - 1.f, hi = static_cast<float>(radius) + 1.f;
    NarrowInterval(k.c, k.s * k.fy, half, &lo, &hi);    // |rx| < half
    NarrowInterval(-k.s, k.c * k.fy, half, &lo, &hi);   // |ry| < half
    if (lo > hi) continue;
    int xs = static_cast<int>(ceilf(x + lo)), xe = static_cast<int>(floorf(x + hi));
    if (xs < 1) xs = 1;
    if (xe > g.width - 2) xe = g.width - 2;
    if (xs > xe) continue;
    RowSamples(g, yy, xs, xe, k, h);
  }
  for (int c = 1; c < kHistCopies; ++c) {
    for (int i = 0; i < kHistSize; ++i) h[i] += h[c * kHistSize + i];
  }
  for (int r = 0; r < 4; ++r) {
    for (int c = 0; c < 4; ++c) {
      const float* src = h + ((r + 1) * kHistCells + (c + 1)) * 8;
      float* dst = out + (r * 4 + c) * 8;
      for (int o = 0; o < 8; ++o) dst[o] = src[o];
    }
  }
}

// The orientation histogram's window around (x, y): radius 3 * 1.5 sigma, clipped to the pixels
// that have gradients, and its separable Gaussian weights (sigma 1.5 sigma). wx has 8 zeros past
// nx for vector loads.
struct OrientationWindow {
  int x0 = 0, y0 = 0, nx = 0, ny = 0;
  float r2max = 0.f;  // squared radius (+ 0.5) of the disc actually sampled
  alignas(32) float wx[128 + 8];
  float wy[128];
  bool Init(const GradientView& g, float x, float y, float sigma) {
    const float sw = 1.5f * sigma;
    const int radius = std::max(1, static_cast<int>(std::lround(3.f * sw)));
    const int ix = static_cast<int>(std::lround(x)), iy = static_cast<int>(std::lround(y));
    x0 = std::max(1, ix - radius);
    y0 = std::max(1, iy - radius);
    const int x1 = std::min(g.width - 2, ix + radius), y1 = std::min(g.height - 2, iy + radius);
    if (x0 > x1 || y0 > y1) return false;
    const float inv2s2 = 1.f / (2.f * sw * sw);
    r2max = static_cast<float>(radius * radius) + 0.5f;
    nx = std::min(128, x1 - x0 + 1);
    ny = std::min(128, y1 - y0 + 1);
    for (int i = 0; i < nx; ++i) {
      const float f = x0 + i - x;
      wx[i] = std::exp(-f * f * inv2s2);
    }
    for (int i = nx; i < nx + 8; ++i) wx[i] = 0.f;
    for (int i = 0; i < ny; ++i) {
      const float f = y0 + i - y;
      wy[i] = std::exp(-f * f * inv2s2);
    }
    return true;
  }
};

// The 3x3 maximum test of Kernels::local_max_row for one pixel.
inline bool IsLocalMax(const float* up, const float* mid, const float* down, int x, float thr) {
  const float v = mid[x];
  return v >= thr && v > mid[x - 1] && v >= mid[x + 1] && v > up[x - 1] && v > up[x] &&
         v > up[x + 1] && v >= down[x - 1] && v >= down[x] && v >= down[x + 1];
}

// Kernels::structure_products for x in [x_begin, n - 1) (x_begin >= 1), with the zero borders.
inline void StructureProductsFrom(const float* up, const float* mid, const float* down, int x_begin,
                                  int n, float* xx, float* yy, float* xy) {
  xx[0] = yy[0] = xy[0] = 0.f;
  for (int x = x_begin; x < n - 1; ++x) {
    const float gx = 0.5f * (mid[x + 1] - mid[x - 1]);
    const float gy = 0.5f * (down[x] - up[x]);
    xx[x] = gx * gx;
    yy[x] = gy * gy;
    xy[x] = gx * gy;
  }
  if (n > 1) xx[n - 1] = yy[n - 1] = xy[n - 1] = 0.f;
}

// Kernels::corner_response for x in [x_begin, n).
inline void CornerResponseFrom(const float* a, const float* b, const float* c, int x_begin, int n,
                               float k, bool harris, float* out) {
  for (int x = x_begin; x < n; ++x) {
    if (harris) {
      const float tr = a[x] + b[x];
      out[x] = a[x] * b[x] - c[x] * c[x] - k * tr * tr;
    } else {
      const float d = a[x] - b[x];
      out[x] = 0.5f * (a[x] + b[x] - std::sqrt(d * d + 4.f * c[x] * c[x]));
    }
  }
}
