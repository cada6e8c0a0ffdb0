// The SIMD kernels of semi-global matching, included by sgm_avx2.cpp (compiled with -mavx2 -mfma
// -mbmi2 -mpopcnt; called only when CpuHasAvx2()) and by sgm_avx512.cpp (also AVX-512 F/BW/VL and
// VPOPCNTDQ; called only when CpuHasAvx512Popcnt()). The includer defines MVR_SGM_KERNELS, the name
// of the function returning the kernel table. Both produce exactly the results of the scalar
// kernels in sgm_scalar.cpp. The AVX-512 build differs only in the Hamming weights (vpopcnt on
// 16 words at a time instead of the nibble table) and in what the compiler makes of the rest with
// 32 vector registers and masked instructions.
//
//  * census: 32 pixels at a time, one compare per neighbour, bits collected in 8 byte planes and
//    transposed into 64-bit words with unpack instructions;
//  * costs: 16 disparities at a time; Hamming weights by the nibble-table popcount (pshufb) and
//    psadbw (the 32-bit census: 32 at a time, one shuffle of a per-pixel table per nibble plane);
//  * aggregation: with 8 paths, path costs as uint16, 16 disparities per register; with 4, as
//    uint8, 32 per register (exact, see "4 paths in uint8"), widened to uint16 for the sum; the
//    horizontal path shifts its previous costs in registers (the previous pixel's stores are still
//    in flight), the row-to-row paths load them shifted from the previous row;
//  * winner-take-all: vector minimum, minpos, and the right view's best match kept in an array
//    indexed by right pixel (reversed, so that a left pixel's disparities are consecutive).
#include <immintrin.h>

#include <algorithm>
#include <cmath>
#include <cstring>
#include <limits>
#include <type_traits>
#include <vector>

#include "stereo/sgm_kernels.h"

// The AVX-512 build: Hamming weights by vpopcnt (the AVX2 build uses nibble tables and, for the
// 32-bit census, byte planes).
#if defined(__AVX512VPOPCNTDQ__) && defined(__AVX512BW__) && defined(__AVX512VL__)
#define MVR_SGM_VPOPCNT 1
#else
#define MVR_SGM_VPOPCNT 0
#endif

namespace mvr::sgm {
namespace {

inline int Clamp(int v, int lo, int hi) {
  return v < lo ? lo : (v > hi ? hi : v);
}

// Scalar census of one pixel (borders), identical to the scalar kernel.
template <int RX, int RY, typename Word, bool kSparse = false>
inline Word CensusPixel(const uint8_t* const* rows, int width, int x) {
  const uint8_t c = rows[RY][x];
  Word bits = 0;
  int bit = 0;
  for (int dy = 0; dy < 2 * RY + 1; ++dy) {
    for (int dx = -RX; dx <= RX; ++dx) {
      if (dy == RY && dx == 0) continue;
      if (kSparse && !InSparse9x7(dx, dy - RY)) continue;
      if (rows[dy][Clamp(x + dx, 0, width - 1)] < c) bits |= Word{1} << bit;
      ++bit;
    }
  }
  return bits;
}

// Collects the census bits of 32 pixels starting at x into byte planes: plane[b] holds bits
// 8b..8b+7 of each pixel.
template <int RX, int RY, int NPlanes, bool kSparse = false>
inline void CensusPlanes(const uint8_t* const* rows, int x, __m256i* planes) {
  const __m256i flip = _mm256_set1_epi8(static_cast<char>(0x80));
  const __m256i c =
      _mm256_xor_si256(_mm256_loadu_si256(reinterpret_cast<const __m256i*>(rows[RY] + x)), flip);
  for (int p = 0; p < NPlanes; ++p) planes[p] = _mm256_setzero_si256();
  int bit = 0;
  for (int dy = 0; dy < 2 * RY + 1; ++dy) {
    for (int dx = -RX; dx <= RX; ++dx) {
      if (dy == RY && dx == 0) continue;
      if (kSparse && !InSparse9x7(dx, dy - RY)) continue;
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
  // 32 pixels at a time; the last block overlaps the previous one instead of a scalar tail.
  auto block = [&](int bx) {
    __m256i p[8];
    CensusPlanes<4, 3, 8>(rows, bx, p);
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
    __m256i* dst = reinterpret_cast<__m256i*>(out + bx);
    for (int i = 0; i < 4; ++i) {
      _mm256_storeu_si256(dst + i, _mm256_permute2x128_si256(o[2 * i], o[2 * i + 1], 0x20));
      _mm256_storeu_si256(dst + 4 + i, _mm256_permute2x128_si256(o[2 * i], o[2 * i + 1], 0x31));
    }
  };
  for (; x + 32 + 4 <= width; x += 32) block(x);
  if (x < width - 4 && width >= 32 + 2 * 4) {
    block(width - 4 - 32);
    x = width - 4;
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
  // 32 pixels at a time; the last block overlaps the previous one instead of a scalar tail.
  auto block = [&](int bx) {
    __m256i p[3];
    CensusPlanes<2, 2, 3>(rows, bx, p);
    const __m256i a0 = _mm256_unpacklo_epi8(p[0], p[1]), a1 = _mm256_unpackhi_epi8(p[0], p[1]);
    const __m256i b0 = _mm256_unpacklo_epi8(p[2], zero), b1 = _mm256_unpackhi_epi8(p[2], zero);
    const __m256i f0 = _mm256_unpacklo_epi16(a0, b0);  // pixels 0..3 | 16..19
    const __m256i f1 = _mm256_unpackhi_epi16(a0, b0);  // 4..7 | 20..23
    const __m256i f2 = _mm256_unpacklo_epi16(a1, b1);  // 8..11 | 24..27
    const __m256i f3 = _mm256_unpackhi_epi16(a1, b1);  // 12..15 | 28..31
    __m256i* dst = reinterpret_cast<__m256i*>(out + bx);
    _mm256_storeu_si256(dst + 0, _mm256_permute2x128_si256(f0, f1, 0x20));
    _mm256_storeu_si256(dst + 1, _mm256_permute2x128_si256(f2, f3, 0x20));
    _mm256_storeu_si256(dst + 2, _mm256_permute2x128_si256(f0, f1, 0x31));
    _mm256_storeu_si256(dst + 3, _mm256_permute2x128_si256(f2, f3, 0x31));
  };
  for (; x + 32 + 2 <= width; x += 32) block(x);
  if (x < width - 2 && width >= 32 + 2 * 2) {
    block(width - 2 - 32);
    x = width - 2;
  }
  for (; x < width; ++x) out[x] = CensusPixel<2, 2, uint32_t>(rows, width, x);
}

void Census9x7SparseRow(const uint8_t* image, int width, int height, int y, uint32_t* out) {
  const uint8_t* rows[7];
  for (int dy = -3; dy <= 3; ++dy) {
    rows[dy + 3] = image + static_cast<size_t>(Clamp(y + dy, 0, height - 1)) * width;
  }
  int x = 0;
  for (; x < std::min(4, width); ++x) out[x] = CensusPixel<4, 3, uint32_t, true>(rows, width, x);
  // 32 pixels at a time; the last block overlaps the previous one instead of a scalar tail.
  auto block = [&](int bx) {
    __m256i p[4];
    CensusPlanes<4, 3, 4, true>(rows, bx, p);
    const __m256i a0 = _mm256_unpacklo_epi8(p[0], p[1]), a1 = _mm256_unpackhi_epi8(p[0], p[1]);
    const __m256i b0 = _mm256_unpacklo_epi8(p[2], p[3]), b1 = _mm256_unpackhi_epi8(p[2], p[3]);
    const __m256i f0 = _mm256_unpacklo_epi16(a0, b0);  // pixels 0..3 | 16..19
    const __m256i f1 = _mm256_unpackhi_epi16(a0, b0);  // 4..7 | 20..23
    const __m256i f2 = _mm256_unpacklo_epi16(a1, b1);  // 8..11 | 24..27
    const __m256i f3 = _mm256_unpackhi_epi16(a1, b1);  // 12..15 | 28..31
    __m256i* dst = reinterpret_cast<__m256i*>(out + bx);
    _mm256_storeu_si256(dst + 0, _mm256_permute2x128_si256(f0, f1, 0x20));
    _mm256_storeu_si256(dst + 1, _mm256_permute2x128_si256(f2, f3, 0x20));
    _mm256_storeu_si256(dst + 2, _mm256_permute2x128_si256(f0, f1, 0x31));
    _mm256_storeu_si256(dst + 3, _mm256_permute2x128_si256(f2, f3, 0x31));
  };
  for (; x + 32 + 4 <= width; x += 32) block(x);
  if (x < width - 4 && width >= 32 + 2 * 4) {
    block(width - 4 - 32);
    x = width - 4;
  }
  for (; x < width; ++x) out[x] = CensusPixel<4, 3, uint32_t, true>(rows, width, x);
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

#if MVR_SGM_VPOPCNT
// Hamming weights of 16 consecutive 64-bit words xor cl, as 16 bytes in order.
inline __m128i Hamming64x16(const uint64_t* r, __m256i cl) {
  const __m512i c = _mm512_broadcast_i64x4(cl);
  const __m512i a = _mm512_popcnt_epi64(_mm512_xor_si512(_mm512_loadu_si512(r), c));
  const __m512i b = _mm512_popcnt_epi64(_mm512_xor_si512(_mm512_loadu_si512(r + 8), c));
  return _mm_unpacklo_epi64(_mm512_cvtepi64_epi8(a), _mm512_cvtepi64_epi8(b));
}

// Hamming weights (x2) of 16 consecutive 32-bit words xor cl, as 16 bytes in order.
inline __m128i Hamming32x16(const uint32_t* r, __m256i cl) {
  const __m512i v = _mm512_xor_si512(_mm512_loadu_si512(r), _mm512_broadcast_i64x4(cl));
  const __m128i b = _mm512_cvtepi32_epi8(_mm512_popcnt_epi32(v));
  return _mm_add_epi8(b, b);
}
#else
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
  return _mm_unpacklo_epi16(_mm256_castsi256_si128(compact), _mm256_extracti128_si256(compact, 1));
}

#endif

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

template <CostKind kKind>
inline __m128i Cost16(const CostRowArgs& a, int x, int j, __m256i cl) {
  if constexpr (kKind == CostKind::kCensus9x7) {
    return Hamming64x16(a.census64_right_rev + j, cl);
  } else if constexpr (kKind == CostKind::kCensus9x7Sparse || kKind == CostKind::kCensus5x5) {
#if MVR_SGM_VPOPCNT
    return Hamming32x16(a.census32_right_rev + j, cl);
#else
    static_assert(kKind == CostKind::kCensus9x7,
                  "the AVX2 build costs the 32-bit census by planes");
    return __m128i{};
#endif
  } else if constexpr (kKind == CostKind::kAdGradient) {
    return AdGradient16(a, x, j);
  } else {
    const __m128i h = Hamming64x16(a.census64_right_rev + j, cl);
    const __m128i ad = AdGradient16(a, x, j);
    return _mm_adds_epu8(h, _mm_and_si128(_mm_srli_epi16(ad, 1), _mm_set1_epi8(0x7F)));
  }
}

template <CostKind kKind>
void CostRowT(const CostRowArgs& a) {
  const int w = a.width, dp = a.dp;
  const __m128i lane = _mm_setr_epi8(0, 1, 2, 3, 4, 5, 6, 7, 8, 9, 10, 11, 12, 13, 14, 15);
  const __m128i invalid = _mm_set1_epi8(static_cast<char>(a.invalid_cost));
  for (int x = 0; x < w; ++x) {
    uint8_t* out = a.out + static_cast<size_t>(x) * dp;
    const int base = w - 1 - x + a.min_disparity + a.rev_pad;
    __m256i cl;
    if constexpr (kKind == CostKind::kCensus9x7 || kKind == CostKind::kCensusAdGradient) {
      cl = _mm256_set1_epi64x(static_cast<long long>(a.census64_left[x]));
    } else if constexpr (kKind == CostKind::kAdGradient) {
      cl = _mm256_setzero_si256();
    } else {
      cl = _mm256_set1_epi32(static_cast<int>(a.census32_left[x]));
    }
    const int lo = KLo(x, w, a.min_disparity);
    const int hi = KHi(x, a.min_disparity, a.num_disparities);
    if (lo == 0 && hi == dp - 1) {
      for (int k = 0; k < dp; k += 16) {
        _mm_store_si128(reinterpret_cast<__m128i*>(out + k), Cost16<kKind>(a, x, base + k, cl));
      }
      continue;
    }
    // Lanes whose right pixel is outside the image (or beyond the real range) get invalid_cost.
    // Indices compared as signed bytes after offsetting into [-128, 127].
    for (int k = 0; k < dp; k += 16) {
      const int first = lo - k, last = hi - k;  // valid lanes of this block: [first, last]
      __m128i c;
      if (first > 15 || last < 0) {
        c = invalid;
      } else {
        c = Cost16<kKind>(a, x, base + k, cl);
        if (first > 0 || last < 15) {
          const __m128i f = _mm_set1_epi8(static_cast<char>(std::max(first, 0)));
          const __m128i l = _mm_set1_epi8(static_cast<char>(std::min(last, 15)));
          const __m128i outside = _mm_or_si128(_mm_cmplt_epi8(lane, f), _mm_cmpgt_epi8(lane, l));
          c = _mm_blendv_epi8(c, invalid, outside);
        }
      }
      _mm_store_si128(reinterpret_cast<__m128i*>(out + k), c);
    }
  }
}

#if !MVR_SGM_VPOPCNT
// Without vpopcnt, the 32-bit census costs from nibble planes: the reversed right census row split
// into its nibbles (plane b holds nibble b of every word, one per byte), so that 32 consecutive
// disparities are 32 consecutive bytes of each plane. The left pixel's nibble n picks the table of
// popcount(n ^ v) over v, and one byte shuffle per plane gives each disparity's count of differing
// bits in that nibble, already in disparity order: no xor or masking per disparity, and no
// horizontal sums, packs or cross-lane shuffles (which the dword layout needs, and which are slow
// on some AVX2 CPUs).
struct XorPopcountTable {
  alignas(16) uint8_t v[16][16];  // [n][v] = popcount(n ^ v)
};
constexpr XorPopcountTable MakeXorPopcountTable() {
  XorPopcountTable t{};
  for (int n = 0; n < 16; ++n) {
    for (int v = 0; v < 16; ++v) {
      const int d = n ^ v;
      t.v[n][v] = static_cast<uint8_t>((d & 1) + ((d >> 1) & 1) + ((d >> 2) & 1) + ((d >> 3) & 1));
    }
  }
  return t;
}
constexpr XorPopcountTable kXorPopcount = MakeXorPopcountTable();

// Splits n words (n a multiple of 8) into eight nibble planes.
inline void SplitNibblePlanes(const uint32_t* words, int n, uint8_t* const* planes) {
  const __m256i group = _mm256_setr_epi8(0, 4, 8, 12, 1, 5, 9, 13, 2, 6, 10, 14, 3, 7, 11, 15, 0, 4,
                                         8, 12, 1, 5, 9, 13, 2, 6, 10, 14, 3, 7, 11, 15);
  // After the in-lane grouping, dwords (lane 0: b0 b1 b2 b3 | lane 1: b0 b1 b2 b3) -> qwords
  // b0..b3.
  const __m256i order = _mm256_setr_epi32(0, 4, 1, 5, 2, 6, 3, 7);
  const __m256i low = _mm256_set1_epi8(0x0F);
  for (int i = 0; i < n; i += 8) {
    const __m256i v = _mm256_loadu_si256(reinterpret_cast<const __m256i*>(words + i));
    const __m256i q = _mm256_permutevar8x32_epi32(_mm256_shuffle_epi8(v, group), order);
    const __m256i nib[2] = {_mm256_and_si256(q, low),
                            _mm256_and_si256(_mm256_srli_epi16(q, 4), low)};
    for (int h = 0; h < 2; ++h) {
      const __m128i lo = _mm256_castsi256_si128(nib[h]), hi = _mm256_extracti128_si256(nib[h], 1);
      _mm_storel_epi64(reinterpret_cast<__m128i*>(planes[0 + h] + i), lo);
      _mm_storel_epi64(reinterpret_cast<__m128i*>(planes[2 + h] + i), _mm_unpackhi_epi64(lo, lo));
      _mm_storel_epi64(reinterpret_cast<__m128i*>(planes[4 + h] + i), hi);
      _mm_storel_epi64(reinterpret_cast<__m128i*>(planes[6 + h] + i), _mm_unpackhi_epi64(hi, hi));
    }
  }
}

// Hamming weights (x2) of disparities j..j+31 against the left word whose nibbles' tables are
// tables[0..kNibbles-1].
template <int kNibbles>
inline __m256i Hamming32x32Nibbles(const uint8_t* const* planes, int j, const __m256i* tables) {
  __m256i sum = _mm256_shuffle_epi8(
      tables[0], _mm256_loadu_si256(reinterpret_cast<const __m256i*>(planes[0] + j)));
  for (int b = 1; b < kNibbles; ++b) {
    sum = _mm256_add_epi8(
        sum, _mm256_shuffle_epi8(
                 tables[b], _mm256_loadu_si256(reinterpret_cast<const __m256i*>(planes[b] + j))));
  }
  return _mm256_add_epi8(sum, sum);
}

template <int kNibbles>
inline __m128i Hamming32x16Nibbles(const uint8_t* const* planes, int j, const __m256i* tables) {
  __m128i sum = _mm_setzero_si128();
  for (int b = 0; b < kNibbles; ++b) {
    sum = _mm_add_epi8(
        sum, _mm_shuffle_epi8(_mm256_castsi256_si128(tables[b]),
                              _mm_loadu_si128(reinterpret_cast<const __m128i*>(planes[b] + j))));
  }
  return _mm_add_epi8(sum, sum);
}

// kPlanes: the census word's bytes in use (the 5x5 census has no fourth byte).
template <int kPlanes>
void CostRowCensus32Planes(const CostRowArgs& args) {
  constexpr int kNibbles = 2 * kPlanes;
  const CostRowArgs a = args;  // (the byte stores below may alias the caller's struct)
  const int w = a.width, dp = a.dp;
  // Every word the row reads: base + k for base <= w - 1 + min_disparity + rev_pad, k < dp.
  const int num_read = w + a.min_disparity + a.rev_pad + dp;
  const int n = (num_read + 7) / 8 * 8;
  thread_local std::vector<uint8_t> storage;
  if (storage.size() < 8 * static_cast<size_t>(n)) storage.resize(8 * static_cast<size_t>(n));
  uint8_t* planes[8];
  for (int b = 0; b < 8; ++b) planes[b] = storage.data() + static_cast<size_t>(b) * n;
  // The last block of 8 may reach past the caller's row (its length is only a bound on reads).
  const int whole = num_read / 8 * 8;
  SplitNibblePlanes(a.census32_right_rev, whole, planes);
  for (int i = whole; i < num_read; ++i) {
    const uint32_t v = a.census32_right_rev[i];
    for (int b = 0; b < 8; ++b) planes[b][i] = static_cast<uint8_t>((v >> (4 * b)) & 15);
  }
  const __m256i lane32 =
      _mm256_setr_epi8(0, 1, 2, 3, 4, 5, 6, 7, 8, 9, 10, 11, 12, 13, 14, 15, 16, 17, 18, 19, 20, 21,
                       22, 23, 24, 25, 26, 27, 28, 29, 30, 31);
  const __m256i invalid = _mm256_set1_epi8(static_cast<char>(a.invalid_cost));
  // Lanes outside [first, last] of a block of 32 (or 16) get invalid_cost.
  auto mask32 = [&](__m256i c, int first, int last) {
    if (first <= 0 && last >= 31) return c;
    const __m256i f = _mm256_set1_epi8(static_cast<char>(std::max(first, 0)));
    const __m256i l = _mm256_set1_epi8(static_cast<char>(std::min(last, 31)));
    const __m256i outside =
        _mm256_or_si256(_mm256_cmpgt_epi8(f, lane32), _mm256_cmpgt_epi8(lane32, l));
    return _mm256_blendv_epi8(c, invalid, outside);
  };
  for (int x = 0; x < w; ++x) {
    uint8_t* out = a.out + static_cast<size_t>(x) * dp;
    const int base = w - 1 - x + a.min_disparity + a.rev_pad;
    const uint32_t word = a.census32_left[x];
    __m256i tables[kNibbles];
    for (int b = 0; b < kNibbles; ++b) {
      tables[b] = _mm256_broadcastsi128_si256(
          _mm_load_si128(reinterpret_cast<const __m128i*>(kXorPopcount.v[(word >> (4 * b)) & 15])));
    }
    const int lo = KLo(x, w, a.min_disparity);
    const int hi = KHi(x, a.min_disparity, a.num_disparities);
    int k = 0;
    if (lo == 0 && hi == dp - 1) {  // every lane valid: most pixels
      for (; k + 32 <= dp; k += 32) {
        _mm256_storeu_si256(reinterpret_cast<__m256i*>(out + k),
                            Hamming32x32Nibbles<kNibbles>(planes, base + k, tables));
      }
      if (k < dp) {
        _mm_storeu_si128(reinterpret_cast<__m128i*>(out + k),
                         Hamming32x16Nibbles<kNibbles>(planes, base + k, tables));
      }
      continue;
    }
    for (; k + 32 <= dp; k += 32) {
      const int first = lo - k, last = hi - k;  // valid lanes of this block: [first, last]
      const __m256i c =
          first > 31 || last < 0
              ? invalid
              : mask32(Hamming32x32Nibbles<kNibbles>(planes, base + k, tables), first, last);
      _mm256_storeu_si256(reinterpret_cast<__m256i*>(out + k), c);
    }
    if (k < dp) {  // a last block of 16
      const int first = lo - k, last = std::min(hi - k, 15);
      const __m256i c =
          first > 15 || last < 0
              ? invalid
              : mask32(
                    _mm256_castsi128_si256(Hamming32x16Nibbles<kNibbles>(planes, base + k, tables)),
                    first, last);
      _mm_storeu_si128(reinterpret_cast<__m128i*>(out + k), _mm256_castsi256_si128(c));
    }
  }
}
#endif

void CostRow(const CostRowArgs& a) {
  switch (a.kind) {
    case CostKind::kCensus9x7:
      return CostRowT<CostKind::kCensus9x7>(a);
#if !MVR_SGM_VPOPCNT
    case CostKind::kCensus9x7Sparse:
      return CostRowCensus32Planes<4>(a);
    case CostKind::kCensus5x5:
      return CostRowCensus32Planes<3>(a);
#else
    case CostKind::kCensus9x7Sparse:
      return CostRowT<CostKind::kCensus9x7Sparse>(a);
    case CostKind::kCensus5x5:
      return CostRowT<CostKind::kCensus5x5>(a);
#endif
    case CostKind::kAdGradient:
      return CostRowT<CostKind::kAdGradient>(a);
    case CostKind::kCensusAdGradient:
      return CostRowT<CostKind::kCensusAdGradient>(a);
  }
}

inline uint16_t HorizontalMin(__m256i v) {
  const __m128i m = _mm_min_epu16(_mm256_castsi256_si128(v), _mm256_extracti128_si256(v, 1));
  return static_cast<uint16_t>(_mm_cvtsi128_si32(_mm_minpos_epu16(m)) & 0xFFFF);
}

// One path update of 16 disparities given the previous values at k-1, k, k+1.
inline __m256i PathUpdate(__m256i pm, __m256i p0, __m256i pp, __m256i p1v, __m256i jump,
                          __m256i prev_min, __m256i cost) {
  // No saturation needed: the guards are kPathInf (0x7FFF), far above any path cost.
  __m256i t = _mm256_add_epi16(_mm256_min_epu16(pm, pp), p1v);
  t = _mm256_min_epu16(t, p0);
  t = _mm256_min_epu16(t, jump);
  return _mm256_add_epi16(_mm256_sub_epi16(t, prev_min), cost);
}

inline __m256i Load(const uint16_t* p) {
  return _mm256_loadu_si256(reinterpret_cast<const __m256i*>(p));
}
inline void Store(uint16_t* p, __m256i v) {
  _mm256_storeu_si256(reinterpret_cast<__m256i*>(p), v);
}

inline int AbsDiff(uint8_t a, uint8_t b) {
  return a > b ? a - b : b - a;
}

inline __m256i LoadCost(const uint8_t* cost, int k) {
  return _mm256_cvtepu8_epi16(_mm_load_si128(reinterpret_cast<const __m128i*>(cost + k)));
}

// A horizontal path whose previous pixel's values `prev` (dense, dp of them) were just stored:
// loaded aligned to those stores and shifted in registers (an unaligned load across two recent
// stores would stall on store forwarding). Call Begin once per pixel, then Step for k = 0, 16, ..
struct HorizontalState {
  const uint16_t* prev;
  int dp;
  __m256i left, mid, minv, jump, best;
  void Begin(const uint16_t* p, int dp_, uint16_t prev_min, uint32_t p2) {
    prev = p;
    dp = dp_;
    left = _mm256_set1_epi16(static_cast<short>(kPathInf));
    mid = Load(p);
    minv = _mm256_set1_epi16(static_cast<short>(prev_min));
    jump = _mm256_set1_epi16(static_cast<short>(prev_min + p2));
    best = _mm256_set1_epi16(-1);
  }
  inline __m256i Step(int k, __m256i p1v, __m256i cost) {
    const __m256i right =
        k + 16 < dp ? Load(prev + k + 16) : _mm256_set1_epi16(static_cast<short>(kPathInf));
    const __m256i m1 = _mm256_alignr_epi8(mid, _mm256_permute2x128_si256(left, mid, 0x21), 14);
    const __m256i p1 = _mm256_alignr_epi8(_mm256_permute2x128_si256(mid, right, 0x21), mid, 2);
    const __m256i v = PathUpdate(m1, mid, p1, p1v, jump, minv, cost);
    best = _mm256_min_epu16(best, v);
    left = mid;
    mid = right;
    return v;
  }
};

// A row-to-row path at one pixel: previous values loaded (shifted) from the previous row.
struct RowPathState {
  const uint16_t* prev;
  uint16_t* cur;
  __m256i minv, jump, best;
  void Begin(const SweepRowArgs& a, int p, int x) {
    const int stride = PathStride(a.dp), s = a.step, w = a.width;
    const int xp = p == 0 ? x - s : (p == 1 ? x : x + s);
    const bool inside = a.grey_prev != nullptr && xp >= 0 && xp < w;
    prev = inside ? a.prev[p] + static_cast<size_t>(xp) * stride + kPathGuard
                  : a.zero_block + kPathGuard;
    const uint16_t pmin = inside ? a.prev_min[p][xp] : 0;
    const uint32_t p2 = inside ? a.p2_lut[AbsDiff(a.grey[x], a.grey_prev[xp])] : 0;
    minv = _mm256_set1_epi16(static_cast<short>(pmin));
    jump = _mm256_set1_epi16(static_cast<short>(pmin + p2));
    cur = a.cur[p] + static_cast<size_t>(x) * stride + kPathGuard;
    best = _mm256_set1_epi16(-1);
  }
  inline __m256i Step(int k, __m256i p1v, __m256i cost) {
    const uint16_t* q = prev + k;
    const __m256i v = PathUpdate(Load(q - 1), Load(q), Load(q + 1), p1v, jump, minv, cost);
    Store(cur + k, v);
    best = _mm256_min_epu16(best, v);
    return v;
  }
};

inline uint32_t P2Between(const SweepRowArgs& a, int x, int xp) {
  return a.p2_lut[AbsDiff(a.grey[x], a.grey[xp])];
}

// 8 paths, first arriver: the horizontal path (from x - step) and the three row-to-row paths,
// their sum streamed to stored16.
void FirstRow8(const SweepRowArgs& args) {
  const SweepRowArgs a = args;  // (the row's stores may alias the caller's struct)
  const int w = a.width, dp = a.dp, s = a.step;
  const __m256i p1v = _mm256_set1_epi16(static_cast<short>(a.p1));
  uint16_t h_min = 0;
  for (int i = 0; i < w; ++i) {
    const int x = s > 0 ? i : w - 1 - i;
    const uint8_t* cost = a.cost + static_cast<size_t>(x) * dp;
    uint16_t* out = a.stored16 + static_cast<size_t>(x) * dp;
    uint16_t* h_cur = a.horizontal + (i & 1) * dp;
    HorizontalState h;
    if (i == 0) {
      h.Begin(a.zero_block + kPathGuard, dp, 0, 0);
    } else {
      h.Begin(a.horizontal + ((i - 1) & 1) * dp, dp, h_min, P2Between(a, x, x - s));
    }
    RowPathState r[3];
    for (int p = 0; p < 3; ++p) r[p].Begin(a, p, x);
    for (int k = 0; k < dp; k += 16) {
      const __m256i c = LoadCost(cost, k);
      const __m256i hv = h.Step(k, p1v, c);
      Store(h_cur + k, hv);
      __m256i sum = hv;
      for (int p = 0; p < 3; ++p) sum = _mm256_add_epi16(sum, r[p].Step(k, p1v, c));
      _mm256_stream_si256(reinterpret_cast<__m256i*>(out + k), sum);
    }
    h_min = HorizontalMin(h.best);
    for (int p = 0; p < 3; ++p) a.cur_min[p][x] = HorizontalMin(r[p].best);
  }
  _mm_sfence();  // streaming stores are weakly ordered: publish them before the row is handed over
}

// The horizontal path coming from the right (x + 1) for the whole row, into a.hrow [W][dp].
void HorizontalFromRight(const SweepRowArgs& args) {
  const SweepRowArgs a = args;  // (the row's stores may alias the caller's struct)
  const int w = a.width, dp = a.dp;
  const __m256i p1v = _mm256_set1_epi16(static_cast<short>(a.p1));
  uint16_t h_min = 0;
  for (int x = w - 1; x >= 0; --x) {
    const uint8_t* cost = a.cost + static_cast<size_t>(x) * dp;
    uint16_t* out = a.hrow + static_cast<size_t>(x) * dp;
    HorizontalState h;
    if (x == w - 1) {
      h.Begin(a.zero_block + kPathGuard, dp, 0, 0);
    } else {
      h.Begin(a.hrow + static_cast<size_t>(x + 1) * dp, dp, h_min, P2Between(a, x, x + 1));
    }
    for (int k = 0; k < dp; k += 16) Store(out + k, h.Step(k, p1v, LoadCost(cost, k)));
    h_min = HorizontalMin(h.best);
  }
}

// --- 4 paths in uint8 ------------------------------------------------------------------------
// With 4 paths every path cost is at most the largest matching cost + P2 <= 255
// (SgmOptions::Check), so the paths run in uint8, 32 disparities per register, exactly: the
// saturating adds only clip terms (a guard + P1, the previous minimum + P2) that are above the
// path's own value anyway. Blocks of 32 disparities; when dp is not a multiple of 32 the last block
// holds 16, computed in the low half of a register whose high half is kept at kPathInf8.

template <bool kHalf>
inline __m256i Load8(const uint8_t* p) {
  if (kHalf) {
    return _mm256_inserti128_si256(_mm256_set1_epi8(-1),
                                   _mm_loadu_si128(reinterpret_cast<const __m128i*>(p)), 0);
  }
  return _mm256_loadu_si256(reinterpret_cast<const __m256i*>(p));
}
inline __m256i Load8(const uint8_t* p, bool half) {
  return half ? Load8<true>(p) : Load8<false>(p);
}
template <bool kHalf>
inline void Store8(uint8_t* p, __m256i v) {
  if (kHalf) {
    _mm_storeu_si128(reinterpret_cast<__m128i*>(p), _mm256_castsi256_si128(v));
  } else {
    _mm256_storeu_si256(reinterpret_cast<__m256i*>(p), v);
  }
}
// Runs block(k, std::false_type) on the whole blocks of 32 disparities and block(k,
// std::true_type) on a last one of 16.
template <typename Block>
inline void ForBlocks8(int dp, Block&& block) {
  int k = 0;
  for (; k + 32 <= dp; k += 32) block(k, std::false_type{});
  if (k < dp) block(k, std::true_type{});
}

inline __m256i HighHalfInf8() {
  return _mm256_inserti128_si256(_mm256_set1_epi8(-1), _mm_setzero_si128(), 0);
}

inline uint16_t HorizontalMin8(__m256i v) {
  __m128i m = _mm_min_epu8(_mm256_castsi256_si128(v), _mm256_extracti128_si256(v, 1));
  m = _mm_min_epu8(m, _mm_srli_si128(m, 8));
  return static_cast<uint16_t>(_mm_cvtsi128_si32(_mm_minpos_epu16(_mm_cvtepu8_epi16(m))) & 0xFFFF);
}

inline __m256i PathUpdate8(__m256i pm, __m256i p0, __m256i pp, __m256i p1v, __m256i jump,
                           __m256i prev_min, __m256i cost) {
  __m256i t = _mm256_adds_epu8(_mm256_min_epu8(pm, pp), p1v);
  t = _mm256_min_epu8(t, p0);
  t = _mm256_min_epu8(t, jump);
  return _mm256_add_epi8(_mm256_sub_epi8(t, prev_min), cost);
}

inline __m256i Jump8(uint16_t prev_min, uint32_t p2) {
  const uint32_t j = prev_min + p2;
  return _mm256_set1_epi8(static_cast<char>(j < 255 ? j : 255));
}

// HorizontalState in uint8.
struct HorizontalState8 {
  const uint8_t* prev;
  int dp;
  __m256i left, mid, minv, jump, best;
  void Begin(const uint8_t* p, int dp_, uint16_t prev_min, uint32_t p2) {
    prev = p;
    dp = dp_;
    left = _mm256_set1_epi8(-1);
    mid = Load8(p, dp < 32);
    minv = _mm256_set1_epi8(static_cast<char>(prev_min));
    jump = Jump8(prev_min, p2);
    best = _mm256_set1_epi8(-1);
  }
  template <bool kHalf>
  inline __m256i Step(int k, __m256i p1v, __m256i cost) {
    const __m256i right = k + 32 < dp ? Load8(prev + k + 32, k + 64 > dp) : _mm256_set1_epi8(-1);
    const __m256i m1 = _mm256_alignr_epi8(mid, _mm256_permute2x128_si256(left, mid, 0x21), 15);
    const __m256i p1 = _mm256_alignr_epi8(_mm256_permute2x128_si256(mid, right, 0x21), mid, 1);
    __m256i v = PathUpdate8(m1, mid, p1, p1v, jump, minv, cost);
    if (kHalf) v = _mm256_or_si256(v, HighHalfInf8());
    best = _mm256_min_epu8(best, v);
    left = mid;
    mid = right;
    return v;
  }
};

// The vertical path in uint8 at one pixel (a.prev8 -> a.cur8).
struct VerticalState8 {
  const uint8_t* prev;
  uint8_t* cur;
  __m256i minv, jump, best;
  void Begin(const SweepRowArgs& a, int x) {
    const size_t offset = static_cast<size_t>(x) * PathStride8(a.dp) + kPathGuard8;
    const bool inside = a.grey_prev != nullptr;
    prev = inside ? a.prev8 + offset : a.zero_block8 + kPathGuard8;
    const uint16_t pmin = inside ? a.prev_min[1][x] : 0;
    const uint32_t p2 = inside ? a.p2_lut[AbsDiff(a.grey[x], a.grey_prev[x])] : 0;
    minv = _mm256_set1_epi8(static_cast<char>(pmin));
    jump = Jump8(pmin, p2);
    cur = a.cur8 + offset;
    best = _mm256_set1_epi8(-1);
  }
  template <bool kHalf>
  inline __m256i Step(int k, __m256i p1v, __m256i cost) {
    const uint8_t* q = prev + k;
    __m256i v = PathUpdate8(Load8<kHalf>(q - 1), Load8<kHalf>(q), Load8<kHalf>(q + 1), p1v, jump,
                            minv, cost);
    if (kHalf) v = _mm256_or_si256(v, HighHalfInf8());
    Store8<kHalf>(cur + k, v);
    best = _mm256_min_epu8(best, v);
    return v;
  }
};

// 4 paths, first arriver: the vertical path, streamed to stored8.
void FirstRow4(const SweepRowArgs& args) {
  const SweepRowArgs a = args;  // (the row's stores may alias the caller's struct)
  const int w = a.width, dp = a.dp;
  const bool aligned32 = dp % 32 == 0;
  const __m256i p1v = _mm256_set1_epi8(static_cast<char>(a.p1));
  for (int x = 0; x < w; ++x) {
    const uint8_t* cost = a.cost + static_cast<size_t>(x) * dp;
    uint8_t* out = a.stored8 + static_cast<size_t>(x) * dp;
    VerticalState8 r;
    r.Begin(a, x);
    ForBlocks8(dp, [&](int k, auto half) {
      constexpr bool kHalf = decltype(half)::value;
      const __m256i v = r.template Step<kHalf>(k, p1v, Load8<kHalf>(cost + k));
      if (aligned32) {
        _mm256_stream_si256(reinterpret_cast<__m256i*>(out + k), v);
      } else {
        _mm_stream_si128(reinterpret_cast<__m128i*>(out + k), _mm256_castsi256_si128(v));
        if (!kHalf) {
          _mm_stream_si128(reinterpret_cast<__m128i*>(out + k + 16),
                           _mm256_extracti128_si256(v, 1));
        }
      }
    });
    a.cur_min[1][x] = HorizontalMin8(r.best);
  }
  _mm_sfence();
}

// The horizontal path coming from the right (x + 1) for the whole row, in uint8 into a.hrow8.
void HorizontalFromRight8(const SweepRowArgs& args) {
  const SweepRowArgs a = args;  // (the row's stores may alias the caller's struct)
  const int w = a.width, dp = a.dp;
  const __m256i p1v = _mm256_set1_epi8(static_cast<char>(a.p1));
  uint16_t h_min = 0;
  for (int x = w - 1; x >= 0; --x) {
    const uint8_t* cost = a.cost + static_cast<size_t>(x) * dp;
    uint8_t* out = a.hrow8 + static_cast<size_t>(x) * dp;
    HorizontalState8 h;
    if (x == w - 1) {
      h.Begin(a.zero_block8 + kPathGuard8, dp, 0, 0);
    } else {
      h.Begin(a.hrow8 + static_cast<size_t>(x + 1) * dp, dp, h_min, P2Between(a, x, x + 1));
    }
    ForBlocks8(dp, [&](int k, auto half) {
      constexpr bool kHalf = decltype(half)::value;
      Store8<kHalf>(out + k, h.template Step<kHalf>(k, p1v, Load8<kHalf>(cost + k)));
    });
    h_min = HorizontalMin8(h.best);
  }
}

// Winner-take-all over the S of one pixel, 16 disparities at a time: lane-wise minimum, second
// minimum and the k of the (first) minimum over the vectors.
template <bool kUnique>
struct WtaState {
  __m256i vmin, vmin2, vidx;
  void Begin() { vmin = vmin2 = vidx = _mm256_set1_epi16(0x7FFF); }
  // partial: some of the disparities are outside [lo, hi] (these count as kPathInf).
  inline void Add(__m256i t, __m256i kv, bool partial, int lo, int hi) {
    if (partial) {
      const __m256i out =
          _mm256_or_si256(_mm256_cmpgt_epi16(_mm256_set1_epi16(static_cast<short>(lo)), kv),
                          _mm256_cmpgt_epi16(kv, _mm256_set1_epi16(static_cast<short>(hi))));
      t = _mm256_or_si256(_mm256_andnot_si256(out, t),
                          _mm256_and_si256(out, _mm256_set1_epi16(0x7FFF)));
    }
    const __m256i lt = _mm256_cmpgt_epi16(vmin, t);
    if (kUnique) vmin2 = _mm256_min_epi16(vmin2, _mm256_max_epi16(vmin, t));
    vmin = _mm256_min_epi16(vmin, t);
    vidx = _mm256_blendv_epi8(vidx, kv, lt);
  }
};

// The disparity of pixel x (valid disparity indices [lo, hi]) from its S in total and the
// winner-take-all state; a.left_best[x] is the index kept (-1: none) for the left-right check.
template <bool kUnique>
inline void PickDisparity(const SweepRowArgs& a, int x, int lo, int hi, const uint16_t* total,
                          const WtaState<kUnique>& s) {
  constexpr short kInf = 0x7FFF;
  const int dp = a.dp;
  a.left_best[x] = -1;
  a.disparity[x] = std::numeric_limits<float>::quiet_NaN();
  if (lo > hi) return;
  const __m256i inf = _mm256_set1_epi16(kInf);
  const int sb = HorizontalMin(s.vmin);
  // The smallest k holding the minimum: the smallest first-minimum index over the lanes whose
  // minimum is sb.
  const __m256i at_min = _mm256_cmpeq_epi16(s.vmin, _mm256_set1_epi16(static_cast<short>(sb)));
  const int best = HorizontalMin(_mm256_blendv_epi8(inf, s.vidx, at_min));
  if (kUnique) {
    // Second best more than one disparity away: per lane the minimum without the excluded
    // k - 1, k, k + 1 (each in a different lane), i.e. the lane's second minimum where the
    // excluded value is the lane's minimum.
    // (In registers: patching lanes through memory would stall on store forwarding.)
    const __m256i lane = _mm256_setr_epi16(0, 1, 2, 3, 4, 5, 6, 7, 8, 9, 10, 11, 12, 13, 14, 15);
    __m256i take2 = _mm256_cmpeq_epi16(lane, _mm256_set1_epi16(static_cast<short>(best & 15)));
    for (int ke : {best - 1, best + 1}) {
      if (ke < 0 || ke >= dp) continue;
      const int value = (ke >= lo && ke <= hi) ? total[ke] : kInf;
      take2 = _mm256_or_si256(
          take2, _mm256_and_si256(
                     _mm256_cmpeq_epi16(lane, _mm256_set1_epi16(static_cast<short>(ke & 15))),
                     _mm256_cmpeq_epi16(s.vmin, _mm256_set1_epi16(static_cast<short>(value)))));
    }
    const int s2 = HorizontalMin(_mm256_blendv_epi8(s.vmin, s.vmin2, take2));
    if (s2 != kInf && s2 * (100 - a.uniqueness_ratio) < sb * 100) return;
  }
  a.left_best[x] = static_cast<int16_t>(best);
  float offset = 0.0f;
  if (best > lo && best < hi) {
    offset = SubpixelOffset(a.subpixel, total[best - 1], sb, total[best + 1], a.subpixel_bias);
  }
  a.disparity[x] = static_cast<float>(a.min_disparity + best) + offset;
}

// The left-right check over the row's S (in a.hrow).
void RightViewCheck(const SweepRowArgs& a) {
  if (a.lr_max_diff < 0) return;
  const int w = a.width, dp = a.dp;
  constexpr short kInf = 0x7FFF;
  const __m256i inf = _mm256_set1_epi16(kInf);
  const __m256i lane = _mm256_setr_epi16(0, 1, 2, 3, 4, 5, 6, 7, 8, 9, 10, 11, 12, 13, 14, 15);
  const __m256i sixteen = _mm256_set1_epi16(16);
  // Right view: right pixel r = x - min_disparity - k keeps the smallest S (smallest k among
  // equals, as x and so k grow) in arrays indexed by j = W - 1 - x + k. A pass of its own: each
  // pixel's loads overlap the previous pixel's stores, which would hold up the main loop.
  std::fill(a.right_min, a.right_min + w + dp, static_cast<uint16_t>(kInf));
  std::fill(a.right_best, a.right_best + w + dp, int16_t{-1});
  for (int x = 0; x < w; ++x) {
    const int lo = KLo(x, w, a.min_disparity);
    const int hi = KHi(x, a.min_disparity, a.num_disparities);
    if (lo > hi) continue;
    const bool partial = lo > 0 || hi < dp - 1;
    const __m256i lo_v = _mm256_set1_epi16(static_cast<short>(lo));
    const __m256i hi_v = _mm256_set1_epi16(static_cast<short>(hi));
    const uint16_t* total = a.hrow + static_cast<size_t>(x) * dp;
    uint16_t* rmin = a.right_min + (w - 1 - x);
    int16_t* rbest = a.right_best + (w - 1 - x);
    __m256i kv = lane;
    for (int k = 0; k < dp; k += 16, kv = _mm256_add_epi16(kv, sixteen)) {
      __m256i t = _mm256_load_si256(reinterpret_cast<const __m256i*>(total + k));
      if (partial) {
        const __m256i out =
            _mm256_or_si256(_mm256_cmpgt_epi16(lo_v, kv), _mm256_cmpgt_epi16(kv, hi_v));
        t = _mm256_or_si256(_mm256_andnot_si256(out, t), _mm256_and_si256(out, inf));
      }
      const __m256i rm = Load(rmin + k);
      const __m256i better = _mm256_cmpgt_epi16(rm, t);
      Store(rmin + k, _mm256_min_epi16(rm, t));
      const __m256i rb = _mm256_loadu_si256(reinterpret_cast<const __m256i*>(rbest + k));
      _mm256_storeu_si256(reinterpret_cast<__m256i*>(rbest + k),
                          _mm256_blendv_epi8(rb, kv, better));
    }
  }
  for (int x = 0; x < w; ++x) {
    const int k = a.left_best[x];
    if (k < 0) continue;
    const int kr = a.right_best[w - 1 - x + k];
    if (kr < 0 || std::abs(kr - k) > a.lr_max_diff) {
      a.disparity[x] = std::numeric_limits<float>::quiet_NaN();
    }
  }
}

// 8 paths, second arriver: runs the three row-to-row paths left to right, adds the stored part and
// picks the disparities on the fly.
//   kInlineH:  the horizontal path from x - 1, computed here
//   kHrow:     a precomputed horizontal path in a.hrow
template <bool kInlineH, bool kHrow, bool kUnique>
void SecondRowT(const SweepRowArgs& args) {
  // A local copy: the row's stores go through uint16_t / float pointers that could alias the
  // caller's struct, which would make every pixel reload each field it reads.
  const SweepRowArgs a = args;
  const int w = a.width, dp = a.dp;
  const __m256i p1v = _mm256_set1_epi16(static_cast<short>(a.p1));
  const __m256i lane = _mm256_setr_epi16(0, 1, 2, 3, 4, 5, 6, 7, 8, 9, 10, 11, 12, 13, 14, 15);
  const __m256i sixteen = _mm256_set1_epi16(16);
  uint16_t h_min = 0;
  for (int x = 0; x < w; ++x) {
    const uint8_t* cost = a.cost + static_cast<size_t>(x) * dp;
    const int lo = KLo(x, w, a.min_disparity);
    const int hi = KHi(x, a.min_disparity, a.num_disparities);
    const bool partial = lo > 0 || hi < dp - 1;
    HorizontalState h;
    uint16_t* h_cur = a.horizontal + (x & 1) * dp;
    if (kInlineH) {
      if (x == 0) {
        h.Begin(a.zero_block + kPathGuard, dp, 0, 0);
      } else {
        h.Begin(a.horizontal + ((x - 1) & 1) * dp, dp, h_min, P2Between(a, x, x - 1));
      }
    }
    RowPathState r[3];
    for (int p = 0; p < 3; ++p) r[p].Begin(a, p, x);
    // The row's S goes to a.hrow (over the horizontal path it replaces, if that is where it was):
    // the right view's best matches are found in a second pass over it.
    uint16_t* total = a.hrow + static_cast<size_t>(x) * dp;
    const uint16_t* st16 = a.stored16 + static_cast<size_t>(x) * dp;
    WtaState<kUnique> wta;
    wta.Begin();
    __m256i kv = lane;
    for (int k = 0; k < dp; k += 16, kv = _mm256_add_epi16(kv, sixteen)) {
      const __m256i c = LoadCost(cost, k);
      __m256i t = _mm256_load_si256(reinterpret_cast<const __m256i*>(st16 + k));
      if (kInlineH) {
        const __m256i hv = h.Step(k, p1v, c);
        Store(h_cur + k, hv);
        t = _mm256_add_epi16(t, hv);
      }
      if (kHrow)
        t = _mm256_add_epi16(t, _mm256_load_si256(reinterpret_cast<const __m256i*>(total + k)));
      for (int p = 0; p < 3; ++p) t = _mm256_add_epi16(t, r[p].Step(k, p1v, c));
      Store(total + k, t);
      wta.Add(t, kv, partial, lo, hi);
    }
    if (kInlineH) h_min = HorizontalMin(h.best);
    for (int p = 0; p < 3; ++p) a.cur_min[p][x] = HorizontalMin(r[p].best);
    PickDisparity<kUnique>(a, x, lo, hi, total, wta);
  }
  RightViewCheck(a);
}

// 4 paths, second arriver, in uint8: the horizontal path from the right (a.hrow8, run first), the
// one from the left and the vertical path; S = the four paths widened to uint16 (pairwise by
// vpmaddubsw), into a.hrow for the sub-pixel fit and the left-right check.
template <bool kUnique>
void SecondRow4T(const SweepRowArgs& args) {
  HorizontalFromRight8(args);
  const SweepRowArgs a = args;  // (the row's stores may alias the caller's struct)
  const int w = a.width, dp = a.dp;
  const __m256i p1v = _mm256_set1_epi8(static_cast<char>(a.p1));
  const __m256i ones = _mm256_set1_epi8(1);
  const __m256i lane = _mm256_setr_epi16(0, 1, 2, 3, 4, 5, 6, 7, 8, 9, 10, 11, 12, 13, 14, 15);
  const __m256i sixteen = _mm256_set1_epi16(16);
  uint16_t h_min = 0;
  for (int x = 0; x < w; ++x) {
    const size_t row = static_cast<size_t>(x) * dp;
    const uint8_t* cost = a.cost + row;
    const int lo = KLo(x, w, a.min_disparity);
    const int hi = KHi(x, a.min_disparity, a.num_disparities);
    const bool partial = lo > 0 || hi < dp - 1;
    HorizontalState8 h;
    uint8_t* h_cur = a.horizontal8 + (x & 1) * dp;
    if (x == 0) {
      h.Begin(a.zero_block8 + kPathGuard8, dp, 0, 0);
    } else {
      h.Begin(a.horizontal8 + ((x - 1) & 1) * dp, dp, h_min, P2Between(a, x, x - 1));
    }
    VerticalState8 r;
    r.Begin(a, x);
    uint16_t* total = a.hrow + row;
    const uint8_t* st8 = a.stored8 + row;
    const uint8_t* hr8 = a.hrow8 + row;
    WtaState<kUnique> wta;
    wta.Begin();
    __m256i kv = lane;
    ForBlocks8(dp, [&](int k, auto half) {
      constexpr bool kHalf = decltype(half)::value;
      const __m256i c = Load8<kHalf>(cost + k);
      const __m256i hv = h.template Step<kHalf>(k, p1v, c);
      Store8<kHalf>(h_cur + k, hv);
      const __m256i vv = r.template Step<kHalf>(k, p1v, c);
      const __m256i st = Load8<kHalf>(st8 + k), hr = Load8<kHalf>(hr8 + k);
      // Per 128-bit lane the low halves hold k 0..7 | 16..23, the high halves 8..15 | 24..31.
      const __m256i lo16 =
          _mm256_add_epi16(_mm256_maddubs_epi16(_mm256_unpacklo_epi8(hv, vv), ones),
                           _mm256_maddubs_epi16(_mm256_unpacklo_epi8(st, hr), ones));
      const __m256i hi16 =
          _mm256_add_epi16(_mm256_maddubs_epi16(_mm256_unpackhi_epi8(hv, vv), ones),
                           _mm256_maddubs_epi16(_mm256_unpackhi_epi8(st, hr), ones));
      const __m256i t0 = _mm256_permute2x128_si256(lo16, hi16, 0x20);
      Store(total + k, t0);
      wta.Add(t0, kv, partial, lo, hi);
      kv = _mm256_add_epi16(kv, sixteen);
      if (!kHalf) {
        const __m256i t1 = _mm256_permute2x128_si256(lo16, hi16, 0x31);
        Store(total + k + 16, t1);
        wta.Add(t1, kv, partial, lo, hi);
        kv = _mm256_add_epi16(kv, sixteen);
      }
    });
    h_min = HorizontalMin8(h.best);
    a.cur_min[1][x] = HorizontalMin8(r.best);
    PickDisparity<kUnique>(a, x, lo, hi, total, wta);
  }
  RightViewCheck(a);
}

void FirstRow(const SweepRowArgs& a) {
  if (a.diagonals) {
    FirstRow8(a);
  } else {
    FirstRow4(a);
  }
}

template <bool kInlineH, bool kHrow>
void SecondRowU(const SweepRowArgs& a) {
  if (a.uniqueness_ratio > 0) {
    SecondRowT<kInlineH, kHrow, true>(a);
  } else {
    SecondRowT<kInlineH, kHrow, false>(a);
  }
}

void SecondRow(const SweepRowArgs& a) {
  if (a.diagonals) {
    if (a.step > 0) {
      SecondRowU<true, false>(a);
    } else {
      HorizontalFromRight(a);
      SecondRowU<false, true>(a);
    }
  } else if (a.uniqueness_ratio > 0) {
    SecondRow4T<true>(a);
  } else {
    SecondRow4T<false>(a);
  }
}

void StreamCopy(const uint8_t* src, size_t n, uint8_t* dst) {
  for (size_t i = 0; i < n; i += 16) {
    _mm_stream_si128(reinterpret_cast<__m128i*>(dst + i),
                     _mm_load_si128(reinterpret_cast<const __m128i*>(src + i)));
  }
  _mm_sfence();
}

}  // namespace

const Kernels& MVR_SGM_KERNELS() {
  static const Kernels k{Census5x5Row, Census9x7Row, Census9x7SparseRow, CostRow,
                         FirstRow,     SecondRow,    StreamCopy};
  return k;
}

}  // namespace mvr::sgm
