// The inner loops of semi-global matching, in a scalar form (sgm_scalar.cpp, the reference) and an
// AVX2 form (sgm_avx2.cpp, compiled with -mavx2 and called only when the CPU has it). Both give
// bit-identical results; the interface is plain pointers so that no Eigen object crosses it.
//
// Layouts (W = width, Dp = number of disparities padded to a multiple of 16, k = disparity index,
// the disparity being min_disparity + k, the right pixel of left pixel x being x - min_disparity - k):
//   cost row       uint8  [W][Dp]
//   aggregated row uint16 [W][Dp]
//   path row       uint16 [W + 1][kPathStride]: pixel x's values at x * stride + kPathGuard, the
//                  kPathGuard values before them 0xFFFF (so that loads at k - 1 and k + 1 see
//                  "infinitely expensive" outside the range); the extra block closes the last guard.
#pragma once

#include <cstddef>
#include <cstdint>

namespace mvr::sgm {

constexpr int kPathGuard = 16;
inline int PathStride(int dp) { return dp + kPathGuard; }

enum class CostKind : int { kCensus5x5 = 0, kCensus9x7 = 1, kAdGradient = 2, kCensusAdGradient = 3 };

// Everything a cost row needs. The right-image arrays are reversed and offset so that for left
// pixel x the right values of disparity indices k = 0..Dp-1 are consecutive:
//   right_xxx_rev[RevBase(x) + k] belongs to right pixel x - min_disparity - k,
// with RevBase(x) = width - 1 - x + min_disparity + rev_pad (rev_pad >= 0 chosen by the caller).
struct CostRowArgs {
  CostKind kind;
  int width;
  int min_disparity;
  int num_disparities;  // real D (<= dp); lanes k >= D get invalid_cost
  int dp;
  int rev_pad;
  uint8_t invalid_cost;  // cost of lanes whose right pixel is outside the image
  const uint32_t* census32_left;      // kCensus5x5
  const uint32_t* census32_right_rev;
  const uint64_t* census64_left;      // kCensus9x7, kCensusAdGradient
  const uint64_t* census64_right_rev;
  const uint8_t* grey_left;           // kAdGradient, kCensusAdGradient
  const uint8_t* grey_right_rev;
  const uint8_t* grad_left;
  const uint8_t* grad_right_rev;
  uint8_t* out;  // [W][dp]
};

// One row of one sweep. A sweep visits the rows in order (top to bottom for the forward sweep)
// and the pixels of a row in order (left to right, step = +1) or the reverse (step = -1). It runs
// the horizontal path (from x - step), the vertical path (from x in the previous row) and, with
// diagonals, the two diagonal paths (from x - step and x + step in the previous row).
struct AggregateRowArgs {
  int width;
  int dp;
  int step;        // +1 or -1
  bool diagonals;  // 8 paths (4 per sweep) instead of 4 (2 per sweep)
  uint16_t p1;
  const uint16_t* p2_lut;     // [256] P2 for an intensity change |dI| along the path
  const uint8_t* cost;        // [W][dp]
  const uint8_t* grey;        // this row of the left image
  const uint8_t* grey_prev;   // the previous row of the sweep (nullptr on its first row)
  // Row-to-row paths: 0 = diagonal from x - step, 1 = vertical, 2 = diagonal from x + step.
  const uint16_t* prev[3];    // path rows of the previous row (all-zero on the first row)
  const uint16_t* prev_min[3];
  uint16_t* cur[3];
  uint16_t* cur_min[3];
  uint16_t* horizontal;       // scratch: 2 path blocks (2 * stride)
  const uint16_t* zero_block; // one path block of zeros (a path's virtual predecessor)
  uint16_t* out;              // [W][dp] sum over the sweep's paths
  bool streaming_out;         // out is not read again soon: write it past the caches
};

// Winner-take-all over the full aggregated cost of one row (first + second), with uniqueness,
// sub-pixel fit and left-right check.
struct WtaRowArgs {
  int width;
  int dp;
  int num_disparities;
  int min_disparity;
  int uniqueness_ratio;  // percent
  int lr_max_diff;       // < 0: no check
  int subpixel;          // 0 none, 1 parabola, 2 equiangular
  int subpixel_bias;     // subtracted from S(k-1) and S(k+1) before the fit (see SgmOptions)
  const uint16_t* first;  // [W][dp]
  uint16_t* second;       // [W][dp]; overwritten with first + second
  uint16_t* right_min;    // scratch [width + dp]
  int16_t* right_best;    // scratch [width + dp]
  int16_t* left_best;     // scratch [width]
  float* disparity;       // [W] out, NaN where invalid
};

struct Kernels {
  void (*census5x5_row)(const uint8_t* image, int width, int height, int y, uint32_t* out);
  void (*census9x7_row)(const uint8_t* image, int width, int height, int y, uint64_t* out);
  void (*cost_row)(const CostRowArgs& args);
  void (*aggregate_row)(const AggregateRowArgs& args);
  void (*wta_row)(const WtaRowArgs& args);
};

const Kernels& ScalarKernels();
const Kernels& Avx2Kernels();  // only valid to call when CpuHasAvx2()

// --- pieces shared by both implementations -------------------------------------------------

// Valid disparity indices of left pixel x: k in [KLo(x), KHi(x)] (empty if KLo > KHi).
inline int KLo(int x, int width, int min_disparity) {
  const int v = x - min_disparity - (width - 1);
  return v > 0 ? v : 0;
}
inline int KHi(int x, int min_disparity, int num_disparities) {
  const int v = x - min_disparity;
  return v < num_disparities - 1 ? v : num_disparities - 1;
}

inline float SubpixelOffset(int mode, int a, int b, int c, int bias) {
  // a = S(k - 1), b = S(k) (the minimum), c = S(k + 1).
  a = a - bias > b ? a - bias : b;
  c = c - bias > b ? c - bias : b;
  if (mode == 1) {
    const int denom = a + c - 2 * b;
    return denom > 0 ? static_cast<float>(a - c) / static_cast<float>(2 * denom) : 0.0f;
  }
  if (mode == 2) {
    const int m = (a - b) > (c - b) ? (a - b) : (c - b);
    return m > 0 ? static_cast<float>(a - c) / static_cast<float>(2 * m) : 0.0f;
  }
  return 0.0f;
}

// Scalar Hamming costs used by both the scalar kernels and the AVX2 border handling.
inline uint8_t AdGradientCost(uint8_t il, uint8_t ir, uint8_t gl, uint8_t gr) {
  const int di = il > ir ? il - ir : ir - il;
  const int dg = gl > gr ? gl - gr : gr - gl;
  const int ci = di < 20 ? di : 20;
  const int cg = 2 * dg < 42 ? 2 * dg : 42;
  return static_cast<uint8_t>(ci + cg);
}

}  // namespace mvr::sgm
