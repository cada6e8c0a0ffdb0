// AVX2 kernels of semi-global matching (compiled with -mavx2 -mfma -mbmi2 -mpopcnt; called only
// when CpuHasAvx2()). They produce exactly the results of the scalar kernels in sgm_scalar.cpp.
//
//  * census: 32 pixels at a time, one compare per neighbour, bits collected in 8 byte planes and
//    transposed into 64-bit words with unpack instructions;
//  * costs: 16 disparities at a time; Hamming weights by the nibble-table popcount (pshufb) and
//    psadbw;
//  * aggregation: path costs as uint16, 16 disparities per register, saturating adds; the
//    horizontal path shifts its previous costs in registers (the previous pixel's stores are still
//    in flight), the row-to-row paths load them shifted from the previous row;
//  * winner-take-all: vector minimum, minpos, and the right view's best match kept in an array
//    indexed by right pixel (reversed, so that a left pixel's disparities are consecutive).
#include <immintrin.h>

#include <algorithm>
#include <cmath>
#include <limits>

#include "stereo/sgm_kernels.h"

namespace mvr::sgm {
namespace {

inline int Clamp(int v, int lo, int hi) { return v < lo ? lo : (v > hi ? hi : v); }

// Scalar census of one pixel (borders), identical to the scalar kernel.
template <int RX, int RY, typename Word>
inline Word CensusPixel(const uint8_t* const* rows, int width, int x) {
  const uint8_t c = rows[RY][x];
  Word bits = 0;
  int bit = 0;
  for (int dy = 0; dy < 2 * RY + 1; ++dy) {
    for (int dx = -RX; dx <= RX; ++dx) {
      if (dy == RY && dx == 0) continue;
      if (rows[dy][Clamp(x + dx, 0, width - 1)] < c) bits |= Word{1} << bit;
      ++bit;
    }
  }
  return bits;
}

// Collects the census bits of 32 pixels starting at x into byte planes: plane[b] holds bits
// 8b..8b+7 of each pixel.
template <int RX, int RY, int NPlanes>
inline void CensusPlanes(const uint8_t* const* rows, int x, __m256i* planes) {
  const __m256i flip = _mm256_set1_epi8(static_cast<char>(0x80));
  const __m256i c = _mm256_xor_si256(
      _mm256_loadu_si256(reinterpret_cast<const __m256i*>(rows[RY] + x)), flip);
  for (int p = 0; p < NPlanes; ++p) planes[p] = _mm256_setzero_si256();
  int bit = 0;
  for (int dy = 0; dy < 2 * RY + 1; ++dy) {
    for (int dx = -RX; dx <= RX; ++dx) {
      if (dy == RY && dx == 0) continue;
      const __m256i n = _mm256_xor_si256(
          _mm256_loadu_si256(reinterpret_cast<const __m256i*>(rows[dy] + x + dx)), flip);
      // neighbour < centre  <=>  centre > neighbour (signed, after flipping the top bit)
      const __m256i lt = _mm256_cmpgt_epi8(c, n);
      planes[bit >> 3] = _mm256_or_si256(
          planes[bit >> 3],
          _mm256_and_si256(lt, _mm256_set1_epi8(static_cast<char>(1 << (bit & 7)))));
      ++bit;
    }
  }
}

void Census9x7Row(const uint8_t* image, int width, int height, int y, uint64_t* out) {
  const uint8_t* rows[7];
  for (int dy = -3; dy <= 3; ++dy) {
    rows[dy + 3] = image + static_cast<size_t>(Clamp(y + dy, 0, height - 1)) * width;
  }
  int x = 0;
  for (; x < std::min(4, width); ++x) out[x] = CensusPixel<4, 3, uint64_t>(rows, width, x);
  for (; x + 32 + 4 <= width; x += 32) {
    __m256i p[8];
    CensusPlanes<4, 3, 8>(rows, x, p);
    const __m256i a0 = _mm256_unpacklo_epi8(p[0], p[1]), a1 = _mm256_unpackhi_epi8(p[0], p[1]);
    const __m256i b0 = _mm256_unpacklo_epi8(p[2], p[3]), b1 = _mm256_unpackhi_epi8(p[2], p[3]);
    const __m256i c0 = _mm256_unpacklo_epi8(p[4], p[5]), c1 = _mm256_unpackhi_epi8(p[4], p[5]);
    const __m256i e0 = _mm256_unpacklo_epi8(p[6], p[7]), e1 = _mm256_unpackhi_epi8(p[6], p[7]);
    __m256i o[8];
    {
      const __m256i f0 = _mm256_unpacklo_epi16(a0, b0), f1 = _mm256_unpackhi_epi16(a0, b0);
      const __m256i g0 = _mm256_unpacklo_epi16(c0, e0), g1 = _mm256_unpackhi_epi16(c0, e0);
      o[0] = _mm256_unpacklo_epi32(f0, g0);  // pixels 0,1 | 16,17
      o[1] = _mm256_unpackhi_epi32(f0, g0);  // 2,3 | 18,19
      o[2] = _mm256_unpacklo_epi32(f1, g1);  // 4,5 | 20,21
      o[3] = _mm256_unpackhi_epi32(f1, g1);  // 6,7 | 22,23
    }
    {
      const __m256i f0 = _mm256_unpacklo_epi16(a1, b1), f1 = _mm256_unpackhi_epi16(a1, b1);
      const __m256i g0 = _mm256_unpacklo_epi16(c1, e1), g1 = _mm256_unpackhi_epi16(c1, e1);
      o[4] = _mm256_unpacklo_epi32(f0, g0);  // 8,9 | 24,25
      o[5] = _mm256_unpackhi_epi32(f0, g0);
      o[6] = _mm256_unpacklo_epi32(f1, g1);
      o[7] = _mm256_unpackhi_epi32(f1, g1);
    }
    __m256i* dst = reinterpret_cast<__m256i*>(out + x);
    for (int i = 0; i < 4; ++i) {
      _mm256_storeu_si256(dst + i, _mm256_permute2x128_si256(o[2 * i], o[2 * i + 1], 0x20));
      _mm256_storeu_si256(dst + 4 + i, _mm256_permute2x128_si256(o[2 * i], o[2 * i + 1], 0x31));
    }
  }
  for (; x < width; ++x) out[x] = CensusPixel<4, 3, uint64_t>(rows, width, x);
}

void Census5x5Row(const uint8_t* image, int width, int height, int y, uint32_t* out) {
  const uint8_t* rows[5];
  for (int dy = -2; dy <= 2; ++dy) {
    rows[dy + 2] = image + static_cast<size_t>(Clamp(y + dy, 0, height - 1)) * width;
  }
  int x = 0;
  for (; x < std::min(2, width); ++x) out[x] = CensusPixel<2, 2, uint32_t>(rows, width, x);
  const __m256i zero = _mm256_setzero_si256();
  for (; x + 32 + 2 <= width; x += 32) {
    __m256i p[3];
    CensusPlanes<2, 2, 3>(rows, x, p);
    const __m256i a0 = _mm256_unpacklo_epi8(p[0], p[1]), a1 = _mm256_unpackhi_epi8(p[0], p[1]);
    const __m256i b0 = _mm256_unpacklo_epi8(p[2], zero), b1 = _mm256_unpackhi_epi8(p[2], zero);
    const __m256i f0 = _mm256_unpacklo_epi16(a0, b0);  // pixels 0..3 | 16..19
    const __m256i f1 = _mm256_unpackhi_epi16(a0, b0);  // 4..7 | 20..23
    const __m256i f2 = _mm256_unpacklo_epi16(a1, b1);  // 8..11 | 24..27
    const __m256i f3 = _mm256_unpackhi_epi16(a1, b1);  // 12..15 | 28..31
    __m256i* dst = reinterpret_cast<__m256i*>(out + x);
    _mm256_storeu_si256(dst + 0, _mm256_permute2x128_si256(f0, f1, 0x20));
    _mm256_storeu_si256(dst + 1, _mm256_permute2x128_si256(f2, f3, 0x20));
    _mm256_storeu_si256(dst + 2, _mm256_permute2x128_si256(f0, f1, 0x31));
    _mm256_storeu_si256(dst + 3, _mm256_permute2x128_si256(f2, f3, 0x31));
  }
  for (; x < width; ++x) out[x] = CensusPixel<2, 2, uint32_t>(rows, width, x);
}

// Byte-wise popcount of v (each byte's count in that byte).
inline __m256i PopcountBytes(__m256i v) {
  const __m256i lut = _mm256_setr_epi8(0, 1, 1, 2, 1, 2, 2, 3, 1, 2, 2, 3, 2, 3, 3, 4, 0, 1, 1, 2,
                                       1, 2, 2, 3, 1, 2, 2, 3, 2, 3, 3, 4);
  const __m256i low = _mm256_set1_epi8(0x0F);
  const __m256i lo = _mm256_and_si256(v, low);
  const __m256i hi = _mm256_and_si256(_mm256_srli_epi16(v, 4), low);
  return _mm256_add_epi8(_mm256_shuffle_epi8(lut, lo), _mm256_shuffle_epi8(lut, hi));
}

// Hamming weights of 16 consecutive 64-bit words xor cl, as 16 bytes in order.
inline __m128i Hamming64x16(const uint64_t* r, __m256i cl) {
  const __m256i zero = _mm256_setzero_si256();
  __m256i s[4];
  for (int i = 0; i < 4; ++i) {
    const __m256i v =
        _mm256_xor_si256(_mm256_loadu_si256(reinterpret_cast<const __m256i*>(r + 4 * i)), cl);
    s[i] = _mm256_sad_epu8(PopcountBytes(v), zero);  // 4 x u64 counts
  }
  // lane 0: c0 c1 c4 c5 | c8 c9 c12 c13 ; lane 1: c2 c3 c6 c7 | c10 c11 c14 c15 (as u16 / u8)
  const __m256i p01 = _mm256_packus_epi32(s[0], s[1]);
  const __m256i p23 = _mm256_packus_epi32(s[2], s[3]);
  const __m256i q = _mm256_packus_epi16(p01, p23);
  const __m256i compact = _mm256_shuffle_epi8(
      q, _mm256_setr_epi8(0, 2, 4, 6, 8, 10, 12, 14, -1, -1, -1, -1, -1, -1, -1, -1, 0, 2, 4, 6, 8,
                          10, 12, 14, -1, -1, -1, -1, -1, -1, -1, -1));
  // lane 0 low 8 bytes: pairs (c0c1)(c4c5)(c8c9)(c12c13); lane 1: (c2c3)(c6c7)(c10c11)(c14c15)
  return _mm_unpacklo_epi16(_mm256_castsi256_si128(compact),
                            _mm256_extracti128_si256(compact, 1));
}

// Hamming weights (x2) of 16 consecutive 32-bit words xor cl, as 16 bytes in order.
inline __m128i Hamming32x16(const uint32_t* r, __m256i cl) {
  const __m256i ones8 = _mm256_set1_epi8(1);
  const __m256i ones16 = _mm256_set1_epi16(1);
  __m256i s[2];
  for (int i = 0; i < 2; ++i) {
    const __m256i v =
        _mm256_xor_si256(_mm256_loadu_si256(reinterpret_cast<const __m256i*>(r + 8 * i)), cl);
    s[i] = _mm256_madd_epi16(_mm256_maddubs_epi16(PopcountBytes(v), ones8), ones16);
  }
  // u16: lane 0 = c0..c3 c8..c11, lane 1 = c4..c7 c12..c15
  const __m256i p = _mm256_permute4x64_epi64(_mm256_packus_epi32(s[0], s[1]), 0xD8);
  const __m128i b = _mm_packus_epi16(_mm256_castsi256_si128(p), _mm256_extracti128_si256(p, 1));
  return _mm_add_epi8(b, b);
}

inline __m128i AbsDiffU8(__m128i a, __m128i b) {
  return _mm_or_si128(_mm_subs_epu8(a, b), _mm_subs_epu8(b, a));
}

inline __m128i AdGradient16(const CostRowArgs& a, int x, int j) {
  const __m128i il = _mm_set1_epi8(static_cast<char>(a.grey_left[x]));
  const __m128i gl = _mm_set1_epi8(static_cast<char>(a.grad_left[x]));
  const __m128i ir = _mm_loadu_si128(reinterpret_cast<const __m128i*>(a.grey_right_rev + j));
  const __m128i gr = _mm_loadu_si128(reinterpret_cast<const __m128i*>(a.grad_right_rev + j));
  const __m128i ci = _mm_min_epu8(AbsDiffU8(il, ir), _mm_set1_epi8(20));
  const __m128i dg = AbsDiffU8(gl, gr);
  const __m128i cg = _mm_min_epu8(_mm_adds_epu8(dg, dg), _mm_set1_epi8(42));
  return _mm_add_epi8(ci, cg);
}

void CostRow(const CostRowArgs& a) {
  for (int x = 0; x < a.width; ++x) {
    uint8_t* out = a.out + static_cast<size_t>(x) * a.dp;
    const int base = a.width - 1 - x + a.min_disparity + a.rev_pad;
    switch (a.kind) {
      case CostKind::kCensus9x7: {
        const __m256i cl = _mm256_set1_epi64x(static_cast<long long>(a.census64_left[x]));
        for (int k = 0; k < a.dp; k += 16) {
          _mm_store_si128(reinterpret_cast<__m128i*>(out + k),
                          Hamming64x16(a.census64_right_rev + base + k, cl));
        }
        break;
      }
      case CostKind::kCensus5x5: {
        const __m256i cl = _mm256_set1_epi32(static_cast<int>(a.census32_left[x]));
        for (int k = 0; k < a.dp; k += 16) {
          _mm_store_si128(reinterpret_cast<__m128i*>(out + k),
                          Hamming32x16(a.census32_right_rev + base + k, cl));
        }
        break;
      }
      case CostKind::kAdGradient: {
        for (int k = 0; k < a.dp; k += 16) {
          _mm_store_si128(reinterpret_cast<__m128i*>(out + k), AdGradient16(a, x, base + k));
        }
        break;
      }
      case CostKind::kCensusAdGradient: {
        const __m256i cl = _mm256_set1_epi64x(static_cast<long long>(a.census64_left[x]));
        for (int k = 0; k < a.dp; k += 16) {
          const __m128i h = Hamming64x16(a.census64_right_rev + base + k, cl);
          const __m128i ad = AdGradient16(a, x, base + k);
          const __m128i half = _mm_and_si128(_mm_srli_epi16(ad, 1), _mm_set1_epi8(0x7F));
          _mm_store_si128(reinterpret_cast<__m128i*>(out + k), _mm_adds_epu8(h, half));
        }
        break;
      }
    }
    const int lo = KLo(x, a.width, a.min_disparity);
    const int hi = KHi(x, a.min_disparity, a.num_disparities);
    for (int k = 0; k < lo && k < a.dp; ++k) out[k] = a.invalid_cost;
    for (int k = std::max(hi + 1, 0); k < a.dp; ++k) out[k] = a.invalid_cost;
  }
}

inline uint16_t HorizontalMin(__m256i v) {
  const __m128i m = _mm_min_epu16(_mm256_castsi256_si128(v), _mm256_extracti128_si256(v, 1));
  return static_cast<uint16_t>(_mm_cvtsi128_si32(_mm_minpos_epu16(m)) & 0xFFFF);
}

// One path update of 16 disparities given the previous values at k-1, k, k+1.
inline __m256i PathUpdate(__m256i pm, __m256i p0, __m256i pp, __m256i p1v, __m256i jump,
                          __m256i prev_min, __m256i cost) {
  __m256i t = _mm256_adds_epu16(_mm256_min_epu16(pm, pp), p1v);
  t = _mm256_min_epu16(t, p0);
  t = _mm256_min_epu16(t, jump);
  return _mm256_add_epi16(_mm256_sub_epi16(t, prev_min), cost);
}

inline __m256i Load(const uint16_t* p) {
  return _mm256_loadu_si256(reinterpret_cast<const __m256i*>(p));
}
inline void Store(uint16_t* p, __m256i v) { _mm256_storeu_si256(reinterpret_cast<__m256i*>(p), v); }

inline int AbsDiff(uint8_t a, uint8_t b) { return a > b ? a - b : b - a; }

template <bool kDiagonals, bool kStream>
void AggregateRowT(const AggregateRowArgs& a) {
  const int w = a.width, dp = a.dp, stride = PathStride(dp), s = a.step;
  const __m256i p1v = _mm256_set1_epi16(static_cast<short>(a.p1));
  const __m256i inf = _mm256_set1_epi16(-1);
  uint16_t h_min = 0;
  constexpr int kFirst = kDiagonals ? 0 : 1;
  constexpr int kLast = kDiagonals ? 2 : 1;
  for (int i = 0; i < w; ++i) {
    const int x = s > 0 ? i : w - 1 - i;
    const uint8_t* cost = a.cost + static_cast<size_t>(x) * dp;
    uint16_t* out = a.out + static_cast<size_t>(x) * dp;
    const uint8_t g = a.grey[x];
    uint16_t* h_cur = a.horizontal + (i & 1) * stride + kPathGuard;
    const uint16_t* h_prev = i == 0 ? a.zero_block + kPathGuard
                                    : a.horizontal + ((i - 1) & 1) * stride + kPathGuard;
    const uint16_t hm = i == 0 ? 0 : h_min;
    const uint32_t p2h = i == 0 ? 0 : a.p2_lut[AbsDiff(g, a.grey[x - s])];
    const __m256i h_minv = _mm256_set1_epi16(static_cast<short>(hm));
    const __m256i h_jump = _mm256_set1_epi16(static_cast<short>(hm + p2h));
    const uint16_t* prev[3];
    uint16_t* cur[3];
    __m256i minv[3], jump[3], best[3];
    for (int p = kFirst; p <= kLast; ++p) {
      const int xp = p == 0 ? x - s : (p == 1 ? x : x + s);
      const bool inside = a.grey_prev != nullptr && xp >= 0 && xp < w;
      prev[p] = inside ? a.prev[p] + static_cast<size_t>(xp) * stride + kPathGuard
                       : a.zero_block + kPathGuard;
      const uint16_t pmin = inside ? a.prev_min[p][xp] : 0;
      const uint32_t p2 = inside ? a.p2_lut[AbsDiff(g, a.grey_prev[xp])] : 0;
      minv[p] = _mm256_set1_epi16(static_cast<short>(pmin));
      jump[p] = _mm256_set1_epi16(static_cast<short>(pmin + p2));
      cur[p] = a.cur[p] + static_cast<size_t>(x) * stride + kPathGuard;
      best[p] = inf;
    }
    __m256i h_best = inf;
    // The horizontal path's previous costs come from the stores of the previous pixel: load
    // them aligned to those stores and shift in registers.
    __m256i hl = Load(h_prev - 16);
    __m256i h0 = Load(h_prev);
    for (int k = 0; k < dp; k += 16) {
      const __m256i c =
          _mm256_cvtepu8_epi16(_mm_load_si128(reinterpret_cast<const __m128i*>(cost + k)));
      const __m256i hr = Load(h_prev + k + 16);
      const __m256i hm1 = _mm256_alignr_epi8(h0, _mm256_permute2x128_si256(hl, h0, 0x21), 14);
      const __m256i hp1 = _mm256_alignr_epi8(_mm256_permute2x128_si256(h0, hr, 0x21), h0, 2);
      const __m256i hv = PathUpdate(hm1, h0, hp1, p1v, h_jump, h_minv, c);
      Store(h_cur + k, hv);
      h_best = _mm256_min_epu16(h_best, hv);
      __m256i sum = hv;
      for (int p = kFirst; p <= kLast; ++p) {
        const uint16_t* q = prev[p] + k;
        const __m256i v = PathUpdate(Load(q - 1), Load(q), Load(q + 1), p1v, jump[p], minv[p], c);
        Store(cur[p] + k, v);
        best[p] = _mm256_min_epu16(best[p], v);
        sum = _mm256_add_epi16(sum, v);
      }
      if (kStream) {
        _mm256_stream_si256(reinterpret_cast<__m256i*>(out + k), sum);
      } else {
        _mm256_store_si256(reinterpret_cast<__m256i*>(out + k), sum);
      }
      hl = h0;
      h0 = hr;
    }
    h_min = HorizontalMin(h_best);
    for (int p = kFirst; p <= kLast; ++p) a.cur_min[p][x] = HorizontalMin(best[p]);
  }
  // Streaming stores are weakly ordered: make them visible before the row is handed over.
  if (kStream) _mm_sfence();
}

void AggregateRow(const AggregateRowArgs& a) {
  if (a.diagonals) {
    a.streaming_out ? AggregateRowT<true, true>(a) : AggregateRowT<true, false>(a);
  } else {
    a.streaming_out ? AggregateRowT<false, true>(a) : AggregateRowT<false, false>(a);
  }
}

void WtaRow(const WtaRowArgs& a) {
  const int w = a.width, dp = a.dp;
  constexpr short kInf = 0x7FFF;
  const __m256i inf = _mm256_set1_epi16(kInf);
  const __m256i lane = _mm256_setr_epi16(0, 1, 2, 3, 4, 5, 6, 7, 8, 9, 10, 11, 12, 13, 14, 15);
  std::fill(a.right_min, a.right_min + w + dp, static_cast<uint16_t>(kInf));
  std::fill(a.right_best, a.right_best + w + dp, int16_t{-1});
  const int ratio = a.uniqueness_ratio;
  for (int x = 0; x < w; ++x) {
    const uint16_t* f = a.first + static_cast<size_t>(x) * dp;
    uint16_t* s = a.second + static_cast<size_t>(x) * dp;
    const int lo = KLo(x, w, a.min_disparity);
    const int hi = KHi(x, a.min_disparity, a.num_disparities);
    a.left_best[x] = -1;
    a.disparity[x] = std::numeric_limits<float>::quiet_NaN();
    const bool partial = lo > 0 || hi < dp - 1;
    const __m256i lo_v = _mm256_set1_epi16(static_cast<short>(lo));
    const __m256i hi_v = _mm256_set1_epi16(static_cast<short>(hi));
    uint16_t* rmin = a.right_min + (w - 1 - x);
    int16_t* rbest = a.right_best + (w - 1 - x);
    __m256i vmin = inf;
    for (int k = 0; k < dp; k += 16) {
      __m256i t = _mm256_add_epi16(_mm256_load_si256(reinterpret_cast<const __m256i*>(f + k)),
                                   _mm256_load_si256(reinterpret_cast<const __m256i*>(s + k)));
      _mm256_store_si256(reinterpret_cast<__m256i*>(s + k), t);
      const __m256i kv = _mm256_add_epi16(lane, _mm256_set1_epi16(static_cast<short>(k)));
      if (partial) {
        const __m256i out =
            _mm256_or_si256(_mm256_cmpgt_epi16(lo_v, kv), _mm256_cmpgt_epi16(kv, hi_v));
        t = _mm256_blendv_epi8(t, inf, out);
      }
      const __m256i rm = Load(rmin + k);
      const __m256i better = _mm256_cmpgt_epi16(rm, t);
      Store(rmin + k, _mm256_min_epi16(rm, t));
      const __m256i rb = _mm256_loadu_si256(reinterpret_cast<const __m256i*>(rbest + k));
      _mm256_storeu_si256(reinterpret_cast<__m256i*>(rbest + k), _mm256_blendv_epi8(rb, kv, better));
      vmin = _mm256_min_epi16(vmin, t);
    }
    if (lo > hi) continue;
    const int sb = HorizontalMin(vmin);
    const __m256i sb_v = _mm256_set1_epi16(static_cast<short>(sb));
    int best = -1;
    for (int k = lo / 16 * 16; k < dp; k += 16) {
      const __m256i t = _mm256_load_si256(reinterpret_cast<const __m256i*>(s + k));
      const __m256i kv = _mm256_add_epi16(lane, _mm256_set1_epi16(static_cast<short>(k)));
      __m256i eq = _mm256_cmpeq_epi16(t, sb_v);
      if (partial) eq = _mm256_andnot_si256(_mm256_cmpgt_epi16(lo_v, kv), eq);
      const unsigned m = static_cast<unsigned>(_mm256_movemask_epi8(eq));
      if (m) {
        best = k + static_cast<int>(__builtin_ctz(m)) / 2;
        break;
      }
    }
    if (ratio > 0) {
      // Second best more than one disparity away.
      const __m256i bm2 = _mm256_set1_epi16(static_cast<short>(best - 2));
      const __m256i bp2 = _mm256_set1_epi16(static_cast<short>(best + 2));
      __m256i vmin2 = inf;
      for (int k = 0; k < dp; k += 16) {
        const __m256i t = _mm256_load_si256(reinterpret_cast<const __m256i*>(s + k));
        const __m256i kv = _mm256_add_epi16(lane, _mm256_set1_epi16(static_cast<short>(k)));
        __m256i out = _mm256_and_si256(_mm256_cmpgt_epi16(kv, bm2), _mm256_cmpgt_epi16(bp2, kv));
        if (partial) {
          out = _mm256_or_si256(
              out, _mm256_or_si256(_mm256_cmpgt_epi16(lo_v, kv), _mm256_cmpgt_epi16(kv, hi_v)));
        }
        vmin2 = _mm256_min_epi16(vmin2, _mm256_blendv_epi8(t, inf, out));
      }
      const int s2 = HorizontalMin(vmin2);
      if (s2 != kInf && s2 * (100 - ratio) < sb * 100) continue;
    }
    a.left_best[x] = static_cast<int16_t>(best);
    float offset = 0.0f;
    if (best > lo && best < hi) offset = SubpixelOffset(a.subpixel, s[best - 1], sb, s[best + 1], a.subpixel_bias);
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

}  // namespace

const Kernels& Avx2Kernels() {
  static const Kernels k{Census5x5Row, Census9x7Row, CostRow, AggregateRow, WtaRow};
  return k;
}

}  // namespace mvr::sgm
