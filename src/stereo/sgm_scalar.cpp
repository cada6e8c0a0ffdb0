// Scalar reference kernels of semi-global matching (see sgm_kernels.h).
#include <algorithm>
#include <cmath>
#include <cstring>
#include <limits>
#include <vector>

#include "stereo/sgm_kernels.h"

namespace mvr::sgm {
namespace {

inline int Clamp(int v, int lo, int hi) {
  return v < lo ? lo : (v > hi ? hi : v);
}

// Census bit of neighbour q: 1 if I(q) < I(p). Pixels outside the image are replaced by the
// nearest border pixel. Bits are numbered in the window's row-major order, centre skipped.
void Census5x5Row(const uint8_t* image, int width, int height, int y, uint32_t* out) {
  const uint8_t* rows[5];
  for (int dy = -2; dy <= 2; ++dy)
    rows[dy + 2] = image + static_cast<size_t>(Clamp(y + dy, 0, height - 1)) * width;
  for (int x = 0; x < width; ++x) {
    const uint8_t c = rows[2][x];
    uint32_t bits = 0;
    int bit = 0;
    for (int dy = 0; dy < 5; ++dy) {
      for (int dx = -2; dx <= 2; ++dx) {
        if (dy == 2 && dx == 0) continue;
        if (rows[dy][Clamp(x + dx, 0, width - 1)] < c) bits |= 1u << bit;
        ++bit;
      }
    }
    out[x] = bits;
  }
}

void Census9x7Row(const uint8_t* image, int width, int height, int y, uint64_t* out) {
  const uint8_t* rows[7];
  for (int dy = -3; dy <= 3; ++dy)
    rows[dy + 3] = image + static_cast<size_t>(Clamp(y + dy, 0, height - 1)) * width;
  for (int x = 0; x < width; ++x) {
    const uint8_t c = rows[3][x];
    uint64_t bits = 0;
    int bit = 0;
    for (int dy = 0; dy < 7; ++dy) {
      for (int dx = -4; dx <= 4; ++dx) {
        if (dy == 3 && dx == 0) continue;
        if (rows[dy][Clamp(x + dx, 0, width - 1)] < c) bits |= uint64_t{1} << bit;
        ++bit;
      }
    }
    out[x] = bits;
  }
}

void Census9x7SparseRow(const uint8_t* image, int width, int height, int y, uint32_t* out) {
  const uint8_t* rows[7];
  for (int dy = -3; dy <= 3; ++dy)
    rows[dy + 3] = image + static_cast<size_t>(Clamp(y + dy, 0, height - 1)) * width;
  for (int x = 0; x < width; ++x) {
    const uint8_t c = rows[3][x];
    uint32_t bits = 0;
    int bit = 0;
    for (int dy = -3; dy <= 3; ++dy) {
      for (int dx = -4; dx <= 4; ++dx) {
        if (!InSparse9x7(dx, dy)) continue;
        if (rows[dy + 3][Clamp(x + dx, 0, width - 1)] < c) bits |= 1u << bit;
        ++bit;
      }
    }
    out[x] = bits;
  }
}

inline uint8_t PixelCost(const CostRowArgs& a, int x, int j) {
  switch (a.kind) {
    case CostKind::kCensus9x7Sparse:
    case CostKind::kCensus5x5:
      return static_cast<uint8_t>(2 *
                                  __builtin_popcount(a.census32_left[x] ^ a.census32_right_rev[j]));
    case CostKind::kCensus9x7:
      return static_cast<uint8_t>(
          __builtin_popcountll(a.census64_left[x] ^ a.census64_right_rev[j]));
    case CostKind::kAdGradient:
      return AdGradientCost(a.grey_left[x], a.grey_right_rev[j], a.grad_left[x],
                            a.grad_right_rev[j]);
    case CostKind::kCensusAdGradient: {
      const int h = __builtin_popcountll(a.census64_left[x] ^ a.census64_right_rev[j]);
      const int ad =
          AdGradientCost(a.grey_left[x], a.grey_right_rev[j], a.grad_left[x], a.grad_right_rev[j]);
      return static_cast<uint8_t>(std::min(255, h + (ad >> 1)));
    }
  }
  return 0;
}

void CostRow(const CostRowArgs& a) {
  for (int x = 0; x < a.width; ++x) {
    uint8_t* out = a.out + static_cast<size_t>(x) * a.dp;
    const int base = a.width - 1 - x + a.min_disparity + a.rev_pad;
    const int lo = KLo(x, a.width, a.min_disparity);
    const int hi = KHi(x, a.min_disparity, a.num_disparities);
    for (int k = 0; k < a.dp; ++k) {
      out[k] = (k >= lo && k <= hi) ? PixelCost(a, x, base + k) : a.invalid_cost;
    }
  }
}

// One path step: out[k] = C[k] + min(L[k], L[k-1] + P1, L[k+1] + P1, minL + P2) - minL; returns
// min over k of out.
inline uint16_t PathStep(const uint16_t* prev, uint16_t prev_min, uint32_t p1, uint32_t p2,
                         const uint8_t* cost, int dp, uint16_t* out) {
  const uint32_t jump = prev_min + p2;
  uint32_t best = std::numeric_limits<uint32_t>::max();
  for (int k = 0; k < dp; ++k) {
    uint32_t v = std::min<uint32_t>(prev[k - 1], prev[k + 1]) + p1;
    v = std::min<uint32_t>(v, prev[k]);
    v = std::min<uint32_t>(v, jump);
    v = v - prev_min + cost[k];
    out[k] = static_cast<uint16_t>(v);
    best = std::min(best, v);
  }
  return static_cast<uint16_t>(best);
}

inline int AbsDiff(uint8_t a, uint8_t b) {
  return a > b ? a - b : b - a;
}

// The row-to-row path p (0 = diagonal from x - step, 1 = vertical, 2 = diagonal from x + step) at
// pixel x; returns its values (dp of them) in a.cur[p].
const uint16_t* RowPath(const SweepRowArgs& a, int p, int x) {
  const int stride = PathStride(a.dp), s = a.step, w = a.width;
  const int xp = p == 0 ? x - s : (p == 1 ? x : x + s);
  const bool inside = a.grey_prev != nullptr && xp >= 0 && xp < w;
  const uint16_t* prev = inside ? a.prev[p] + static_cast<size_t>(xp) * stride + kPathGuard
                                : a.zero_block + kPathGuard;
  const uint16_t prev_min = inside ? a.prev_min[p][xp] : 0;
  const uint32_t p2 = inside ? a.p2_lut[AbsDiff(a.grey[x], a.grey_prev[xp])] : 0;
  uint16_t* cur = a.cur[p] + static_cast<size_t>(x) * stride + kPathGuard;
  a.cur_min[p][x] =
      PathStep(prev, prev_min, a.p1, p2, a.cost + static_cast<size_t>(x) * a.dp, a.dp, cur);
  return cur;
}

// The horizontal path of the whole row coming from x - dir, into out [W][dp].
void HorizontalPath(const SweepRowArgs& a, int dir, uint16_t* out) {
  const int w = a.width, dp = a.dp, stride = PathStride(dp);
  std::vector<uint16_t> buf(3 * stride, kPathInf);
  uint16_t m = 0;
  for (int i = 0; i < w; ++i) {
    const int x = dir > 0 ? i : w - 1 - i;
    uint16_t* cur = buf.data() + (i & 1) * stride + kPathGuard;
    const uint16_t* prev =
        i == 0 ? a.zero_block + kPathGuard : buf.data() + ((i - 1) & 1) * stride + kPathGuard;
    const uint32_t p2 = i == 0 ? 0 : a.p2_lut[AbsDiff(a.grey[x], a.grey[x - dir])];
    m = PathStep(prev, i == 0 ? 0 : m, a.p1, p2, a.cost + static_cast<size_t>(x) * dp, dp, cur);
    std::copy(cur, cur + dp, out + static_cast<size_t>(x) * dp);
  }
}

void FirstRow(const SweepRowArgs& a) {
  const int w = a.width, dp = a.dp;
  if (a.diagonals) {
    HorizontalPath(a, a.step, a.hrow);
    for (int x = 0; x < w; ++x) {
      uint16_t* out = a.stored16 + static_cast<size_t>(x) * dp;
      const uint16_t* h = a.hrow + static_cast<size_t>(x) * dp;
      for (int k = 0; k < dp; ++k) out[k] = h[k];
      for (int p = 0; p < 3; ++p) {
        const uint16_t* v = RowPath(a, p, x);
        for (int k = 0; k < dp; ++k) out[k] = static_cast<uint16_t>(out[k] + v[k]);
      }
    }
  } else {
    for (int x = 0; x < w; ++x) {
      const uint16_t* v = RowPath(a, 1, x);
      uint8_t* out = a.stored8 + static_cast<size_t>(x) * dp;
      for (int k = 0; k < dp; ++k) out[k] = static_cast<uint8_t>(std::min<int>(255, v[k]));
    }
  }
}

void SecondRow(const SweepRowArgs& a) {
  const int w = a.width, dp = a.dp;
  const size_t n = static_cast<size_t>(w) * dp;
  // S = stored + this sweep's paths, for the whole row.
  std::vector<uint16_t> total(n), h2;
  if (a.diagonals) {
    HorizontalPath(a, a.step, total.data());
    for (size_t i = 0; i < n; ++i) total[i] = static_cast<uint16_t>(total[i] + a.stored16[i]);
    for (int x = 0; x < w; ++x) {
      uint16_t* t = total.data() + static_cast<size_t>(x) * dp;
      for (int p = 0; p < 3; ++p) {
        const uint16_t* v = RowPath(a, p, x);
        for (int k = 0; k < dp; ++k) t[k] = static_cast<uint16_t>(t[k] + v[k]);
      }
    }
  } else {
    h2.resize(n);
    HorizontalPath(a, +1, total.data());
    HorizontalPath(a, -1, h2.data());
    for (size_t i = 0; i < n; ++i)
      total[i] = static_cast<uint16_t>(total[i] + h2[i] + a.stored8[i]);
    for (int x = 0; x < w; ++x) {
      uint16_t* t = total.data() + static_cast<size_t>(x) * dp;
      const uint16_t* v = RowPath(a, 1, x);
      for (int k = 0; k < dp; ++k) t[k] = static_cast<uint16_t>(t[k] + v[k]);
    }
  }
  // Winner-take-all, left and right views.
  const int nr = w + dp;
  std::fill(a.right_min, a.right_min + nr, std::numeric_limits<uint16_t>::max());
  std::fill(a.right_best, a.right_best + nr, int16_t{-1});
  for (int x = 0; x < w; ++x) {
    const uint16_t* s = total.data() + static_cast<size_t>(x) * dp;
    const int lo = KLo(x, w, a.min_disparity);
    const int hi = KHi(x, a.min_disparity, a.num_disparities);
    a.left_best[x] = -1;
    a.disparity[x] = std::numeric_limits<float>::quiet_NaN();
    if (lo > hi) continue;
    // Right pixel r = x - min_disparity - k has index j = W - 1 - x + k.
    const int jb = w - 1 - x;
    for (int k = lo; k <= hi; ++k) {
      if (s[k] < a.right_min[jb + k]) {
        a.right_min[jb + k] = s[k];
        a.right_best[jb + k] = static_cast<int16_t>(k);
      }
    }
    int best = lo;
    for (int k = lo + 1; k <= hi; ++k) {
      if (s[k] < s[best]) best = k;
    }
    const int sb = s[best];
    if (a.uniqueness_ratio > 0) {
      bool unique = true;
      for (int k = lo; k <= hi; ++k) {
        if ((k < best - 1 || k > best + 1) && s[k] * (100 - a.uniqueness_ratio) < sb * 100) {
          unique = false;
          break;
        }
      }
      if (!unique) continue;
    }
    a.left_best[x] = static_cast<int16_t>(best);
    float offset = 0.0f;
    if (best > lo && best < hi) {
      offset = SubpixelOffset(a.subpixel, s[best - 1], sb, s[best + 1], a.subpixel_bias);
    }
    a.disparity[x] = static_cast<float>(a.min_disparity + best) + offset;
  }
  if (a.lr_max_diff < 0) return;
  for (int x = 0; x < w; ++x) {
    const int k = a.left_best[x];
    if (k < 0) continue;
    const int kr = a.right_best[w - 1 - x + k];
    if (kr < 0 || std::abs(kr - k) > a.lr_max_diff) {
      a.disparity[x] = std::numeric_limits<float>::quiet_NaN();
    }
  }
}

void CopyBytes(const uint8_t* src, size_t n, uint8_t* dst) {
  std::memcpy(dst, src, n);
}

}  // namespace

const Kernels& ScalarKernels() {
  static const Kernels k{Census5x5Row, Census9x7Row, Census9x7SparseRow, CostRow,
                         FirstRow,     SecondRow,    CopyBytes};
  return k;
}

}  // namespace mvr::sgm
