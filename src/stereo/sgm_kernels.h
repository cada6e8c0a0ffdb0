// The inner loops of semi-global matching, in a scalar form (sgm_scalar.cpp, the reference) and an
// AVX2 form (sgm_avx2.cpp, compiled with -mavx2 and called only when the CPU has it). Both give
// bit-identical results; the interface is plain pointers so that no Eigen object crosses it.
//
// Layouts (W = width, Dp = number of disparities padded to a multiple of 16, k = disparity index,
// the disparity being min_disparity + k, the right pixel of left pixel x being x - min_disparity -
// k):
//   cost row       uint8  [W][Dp]
//   aggregated row uint16 [W][Dp]
//   path row       uint16 [W + 1][kPathStride]: pixel x's values at x * stride + kPathGuard, the
//                  kPathGuard values before them kPathInf (so that loads at k - 1 and k + 1 see
//                  "infinitely expensive" outside the range); the extra block closes the last
//                  guard.
#pragma once

#include <cstddef>
#include <cstdint>

namespace mvr::sgm {

constexpr int kPathGuard = 16;
// "Infinitely expensive": above every path cost (at most max cost + P2 <= 255 + 2000) even after
// adding P1 (<= 1000), and below 0x8000 so that plain 16-bit adds never wrap.
constexpr uint16_t kPathInf = 0x7FFF;
inline int PathStride(int dp) {
  return dp + kPathGuard;
}
// The SIMD kernels run the 4 paths in uint8 (exact: a 4-path cost is at most max cost + P2 <= 255,
// see SgmOptions::Check), 32 disparities per register. Their path rows: [W + 1][PathStride8], pixel
// x's values at x * stride + kPathGuard8, the guards kPathInf8.
constexpr int kPathGuard8 = 32;
constexpr uint8_t kPathInf8 = 0xFF;
inline int PathStride8(int dp) {
  return dp + kPathGuard8;
}

enum class CostKind : int {
  kCensus5x5 = 0,  // census32, x2
  kCensus9x7 = 1,  // census64
  kAdGradient = 2,
  kCensusAdGradient = 3,  // census64 + AD-gradient / 2
  kCensus9x7Sparse = 4,   // census32 (checkerboard of 9x7), x2
};

// The checkerboard of the 9x7 window used by the sparse census: (dx + dy) even, centre excluded.
constexpr bool InSparse9x7(int dx, int dy) {
  return ((dx + dy) & 1) == 0 && !(dx == 0 && dy == 0);
}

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
  uint8_t invalid_cost;           // cost of lanes whose right pixel is outside the image
  const uint32_t* census32_left;  // kCensus5x5, kCensus9x7Sparse
  const uint32_t* census32_right_rev;
  const uint64_t* census64_left;  // kCensus9x7, kCensusAdGradient
  const uint64_t* census64_right_rev;
  const uint8_t* grey_left;  // kAdGradient, kCensusAdGradient
  const uint8_t* grey_right_rev;
  const uint8_t* grad_left;
  const uint8_t* grad_right_rev;
  uint8_t* out;  // [W][dp]
};

// One row of one sweep. A sweep visits the rows in order (top to bottom for the forward sweep,
// step = +1; bottom to top for the backward one, step = -1). Per row it runs:
//   8 paths: the horizontal path coming from x - step, the vertical path and the two diagonals
//            coming from x - step and x + step in the previous row of the sweep;
//   4 paths: the vertical path (and, as second arriver, both horizontal paths).
// The first sweep to reach a row stores what it computed (FirstRow); the second computes its
// paths, adds the stored part and picks the disparities (SecondRow). In 4-path mode the first
// sweep stores only its vertical path, saturated to uint8 (a path cost is at most max cost + P2,
// so this is exact while that is below 256), and the second sweep runs the vertical and both
// horizontal paths. Either way S is the plain sum of the paths, whichever sweep came first.
//
// Winner-take-all (second arriver): S(k) = stored + this sweep's paths; the smallest S wins (the
// smallest k among equals), must beat every S more than one disparity away by the uniqueness
// margin, gets a sub-pixel offset, and the right view's best match (smallest S over the left
// pixels seeing a right pixel, the smallest k among equals) decides the left-right check.
struct SweepRowArgs {
  int width;
  int dp;
  int step;        // +1 or -1
  bool diagonals;  // 8 paths instead of 4
  uint16_t p1;
  const uint16_t* p2_lut;    // [256] P2 for an intensity change |dI| along the path
  const uint8_t* cost;       // [W][dp]
  const uint8_t* grey;       // this row of the left image
  const uint8_t* grey_prev;  // the previous row of the sweep (nullptr on its first row)
  // Row-to-row paths: 0 = diagonal from x - step, 1 = vertical, 2 = diagonal from x + step.
  const uint16_t* prev[3];  // path rows of the previous row
  const uint16_t* prev_min[3];
  uint16_t* cur[3];
  uint16_t* cur_min[3];
  uint16_t* horizontal;        // scratch: 3 path blocks
  const uint16_t* zero_block;  // one path block of zeros (a path's virtual predecessor)
  uint16_t* hrow;              // scratch [W][dp]: a horizontal path of the whole row
  // The same for the uint8 paths of the SIMD kernels (4 paths; the scalar kernels ignore them).
  const uint8_t* prev8;  // vertical path row of the previous row
  uint8_t* cur8;
  uint8_t* horizontal8;        // scratch: 2 blocks of dp
  const uint8_t* zero_block8;  // kPathGuard8 guards, dp zeros, kPathGuard8 guards
  uint8_t* hrow8;              // scratch [W][dp]
  // FirstRow output / SecondRow input: [W][dp], uint16 (8 paths) or uint8 (4 paths).
  uint16_t* stored16;
  uint8_t* stored8;
  // SecondRow: winner-take-all.
  int num_disparities;
  int min_disparity;
  int uniqueness_ratio;  // percent
  int lr_max_diff;       // < 0: no check
  int subpixel;          // 0 none, 1 parabola, 2 equiangular
  int subpixel_bias;     // subtracted from S(k-1) and S(k+1) before the fit (see SgmOptions)
  uint16_t* total;       // scratch [dp + 16]
  uint16_t* right_min;   // scratch [width + dp]
  int16_t* right_best;   // scratch [width + dp]
  int16_t* left_best;    // scratch [width]
  float* disparity;      // [W] out, NaN where invalid
};

struct Kernels {
  void (*census5x5_row)(const uint8_t* image, int width, int height, int y, uint32_t* out);
  void (*census9x7_row)(const uint8_t* image, int width, int height, int y, uint64_t* out);
  void (*census9x7_sparse_row)(const uint8_t* image, int width, int height, int y, uint32_t* out);
  void (*cost_row)(const CostRowArgs& args);
  void (*first_row)(const SweepRowArgs& args);
  void (*second_row)(const SweepRowArgs& args);
  // Copies n bytes (a multiple of 16, both 16-byte aligned), past the caches where possible.
  void (*stream_copy)(const uint8_t* src, size_t n, uint8_t* dst);
};

const Kernels& ScalarKernels();
const Kernels& Avx2Kernels();    // only valid to call when CpuHasAvx2()
const Kernels& Avx512Kernels();  // only valid to call when CpuHasAvx512Popcnt()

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
