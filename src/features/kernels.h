// The hot loops of feature extraction, in two builds: kernels_scalar.cpp (baseline x86-64) and
// kernels_avx2.cpp (AVX2 + FMA, compiled with -mavx2 -mfma, used only when CpuHasAvx2()).
// Interfaces take plain pointers only (no Eigen, no std containers), so the AVX2 translation unit
// instantiates nothing that the baseline code could pick up.
#pragma once

#include <cstdint>

namespace mvr::features_internal {

// Gradient magnitude and angle maps of one image (row stride = width).
struct GradientView {
  const float* mag = nullptr;
  const float* ang = nullptr;  // atan2(gy, gx) in [0, 2*pi), y pointing down
  int width = 0;
  int height = 0;
};

struct Kernels {
  // out[x] = sum_{k=0}^{2r} w[k] * in[x + k] for x in [0, n); `in` holds n + 2r values.
  void (*convolve_row)(const float* in, int n, const float* w, int r, float* out);
  // out[x] = sum_{k=0}^{2r} w[k] * rows[k][x] for x in [0, n).
  void (*convolve_cols)(const float* const* rows, int n, const float* w, int r, float* out);
  // out[x] = a[x] - b[x].
  void (*subtract)(const float* a, const float* b, int n, float* out);
  // Central-difference gradient of row `mid` for x in [1, n-1): mag = |g| and ang = atan2 in
  // [0, 2 pi) (fast approximation, error < 2e-5 rad); up/down are the rows above and below.
  void (*gradient_polar)(const float* up, const float* mid, const float* down, int n, float* mag,
                         float* ang);
  // DoG extrema candidates of the middle row of the middle level, x in [x0, x1): rows[3*l + j]
  // is row j (above, centre, below) of level l (below, centre, above in scale). A candidate is
  // strictly larger (smaller) than its 26 neighbours and >= threshold (<= -threshold). Writes
  // the x of each candidate to out (room for x1 - x0) and returns how many.
  int (*extrema_row)(const float* const* rows, int x0, int x1, float threshold, int* out);
  // Raw SIFT descriptor histogram (4x4 cells x 8 orientations, UBC layout, not normalised) of
  // the keypoint at (x, y) (pixel-index coordinates of the gradient maps) with blur sigma and
  // orientation angle (radians, y down).
  void (*descriptor_hist)(const GradientView& g, float x, float y, float sigma, float angle,
                          float* hist128);
  // Structure-tensor products of row `mid` from central differences (gx = (mid[x+1] - mid[x-1])
  // / 2, gy = (down[x] - up[x]) / 2): xx = gx^2, yy = gy^2, xy = gx gy for x in [1, n-1), zero
  // at x = 0 and n - 1.
  void (*structure_products)(const float* up, const float* mid, const float* down, int n, float* xx,
                             float* yy, float* xy);
  // Corner response of the smoothed tensor (a, b; b, c): a b - c^2 - k (a + b)^2 when harris,
  // else the smaller eigenvalue (a + b - sqrt((a - b)^2 + 4 c^2)) / 2.
  void (*corner_response)(const float* a, const float* b, const float* c, int n, float k,
                          bool harris, float* out);
  // 3x3 maxima of the middle row for x in [x0, x1): v = mid[x] >= threshold, larger than the
  // neighbours before it in scan order (the row above and mid[x - 1]) and not smaller than those
  // after it (so a plateau gives exactly its first pixel). Writes their x to out (room for
  // x1 - x0) and returns how many.
  int (*local_max_row)(const float* up, const float* mid, const float* down, int x0, int x1,
                       float threshold, int* out);
  // Raw orientation histogram (kOrientationBins bins over [0, 2 pi), linear interpolation between
  // neighbouring bins, plus one wrap-around bin at the end) of the gradients within 3 * 1.5 sigma
  // of (x, y), Gaussian-weighted with sigma 1.5 sigma.
  void (*orientation_hist)(const GradientView& g, float x, float y, float sigma, float* hist);
  // Raw 128-bin histogram -> stored bytes: L2-normalise, clip at 0.2, renormalise (and for
  // RootSIFT: L1-normalise and take square roots), then min(255, round(512 * v)).
  void (*finalize_descriptor)(const float* hist128, bool root_sift, uint8_t* out);
};

constexpr int kOrientationBins = 36;

// The AVX2 kernels when use_simd and the CPU has AVX2 + FMA (with the AVX-512 convolutions when
// use_avx512 and the CPU has AVX-512 F/BW/VL), the scalar ones otherwise.
const Kernels& GetKernels(bool use_simd, bool use_avx512 = true);

namespace scalar {
const Kernels& GetKernels();
}
namespace avx2 {
const Kernels& GetKernels();
}
namespace avx512 {
const Kernels& GetKernels();
}

}  // namespace mvr::features_internal
