// AVX-512 VNNI kernel of the uint8 brute-force matcher (compiled with AVX-512 flags; called only
// when the CPU has AVX-512 F/BW/VL/VNNI). 8 rows x 32 columns per micro-kernel: 16 accumulators
// of 16 int32 dot products, vpdpbusd on 4 bytes of 16 columns at a time (columns as uint8, the
// broadcast row bytes as int8 a - 128, corrected through the column sums).
// GCC 12 warns falsely inside its own AVX-512 headers (GCC bug 105593).
#pragma GCC diagnostic ignored "-Wmaybe-uninitialized"
#include <immintrin.h>

#include <climits>

#include "matching/bruteforce_kernels.h"

namespace mvr::internal {
namespace {

inline void UpdateLanes(__m512i d, __m512i id, __m512i* b1, __m512i* b2, __m512i* idx) {
  const __mmask16 better = _mm512_cmplt_epi32_mask(d, *b1);
  *b2 = _mm512_min_epi32(*b2, _mm512_max_epi32(*b1, d));
  *b1 = _mm512_min_epi32(*b1, d);
  *idx = _mm512_mask_mov_epi32(*idx, better, id);
}

}  // namespace

void NearestTwoU8Avx512Vnni(const U8KernelArgs& g) {
  constexpr int MR = 8;
  const int kbytes = g.k * 4;
  const auto* rows = static_cast<const int8_t*>(g.rows);
  const auto* cols = static_cast<const uint8_t*>(g.cols);
  const __m512i vmax = _mm512_set1_epi32(INT_MAX);
  const __m512i vneg = _mm512_set1_epi32(-1);
  const __m512i iota = _mm512_setr_epi32(0, 1, 2, 3, 4, 5, 6, 7, 8, 9, 10, 11, 12, 13, 14, 15);
  for (int j = 0; j < g.n_cols_padded; j += 16) {
    _mm512_storeu_si512(g.col_b1 + j, vmax);
    _mm512_storeu_si512(g.col_b2 + j, vmax);
    _mm512_storeu_si512(g.col_idx + j, vneg);
  }
  alignas(64) int32_t rs_b1[MR][16], rs_b2[MR][16], rs_idx[MR][16];
  for (int rb = 0; rb < g.n_rows_padded; rb += MR) {
    for (int r = 0; r < MR; ++r) {
      _mm512_store_si512(rs_b1[r], vmax);
      _mm512_store_si512(rs_b2[r], vmax);
      _mm512_store_si512(rs_idx[r], vneg);
    }
    const int8_t* A = rows + static_cast<size_t>(rb) * kbytes;
    const int valid_rows = g.n_rows - rb < MR ? g.n_rows - rb : MR;
    for (int cb = 0; cb < g.n_cols_padded; cb += 32) {
      const uint8_t* B0 = cols + static_cast<size_t>(cb) * kbytes;
      const uint8_t* B1 = B0 + static_cast<size_t>(16) * kbytes;
      __m512i acc[MR][2];
#pragma GCC unroll 8
      for (int r = 0; r < MR; ++r) acc[r][0] = acc[r][1] = _mm512_setzero_si512();
      for (int kk = 0; kk < g.k; ++kk) {
        const __m512i b0 = _mm512_loadu_si512(B0 + 64 * kk);
        const __m512i b1 = _mm512_loadu_si512(B1 + 64 * kk);
#pragma GCC unroll 8
        for (int r = 0; r < MR; ++r) {
          int32_t word;
          __builtin_memcpy(&word, A + static_cast<size_t>(r) * kbytes + 4 * kk, 4);
          const __m512i a = _mm512_set1_epi32(word);
          acc[r][0] = _mm512_dpbusd_epi32(acc[r][0], b0, a);
          acc[r][1] = _mm512_dpbusd_epi32(acc[r][1], b1, a);
        }
      }
      const __m512i nb0 = _mm512_loadu_si512(g.col_norm + cb);
      const __m512i nb1 = _mm512_loadu_si512(g.col_norm + cb + 16);
      const __m512i id0 = _mm512_add_epi32(iota, _mm512_set1_epi32(cb));
      const __m512i id1 = _mm512_add_epi32(iota, _mm512_set1_epi32(cb + 16));
      __m512i c0b1 = _mm512_loadu_si512(g.col_b1 + cb),
              c1b1 = _mm512_loadu_si512(g.col_b1 + cb + 16);
      __m512i c0b2 = _mm512_loadu_si512(g.col_b2 + cb),
              c1b2 = _mm512_loadu_si512(g.col_b2 + cb + 16);
      __m512i c0id = _mm512_loadu_si512(g.col_idx + cb);
      __m512i c1id = _mm512_loadu_si512(g.col_idx + cb + 16);
#pragma GCC unroll 8
      for (int r = 0; r < MR; ++r) {
        const __m512i na = _mm512_set1_epi32(g.row_norm[rb + r]);
        const __m512i d0 =
            _mm512_sub_epi32(_mm512_add_epi32(na, nb0), _mm512_slli_epi32(acc[r][0], 1));
        const __m512i d1 =
            _mm512_sub_epi32(_mm512_add_epi32(na, nb1), _mm512_slli_epi32(acc[r][1], 1));
        __m512i b1 = _mm512_load_si512(rs_b1[r]);
        __m512i b2 = _mm512_load_si512(rs_b2[r]);
        __m512i ix = _mm512_load_si512(rs_idx[r]);
        UpdateLanes(d0, id0, &b1, &b2, &ix);
        UpdateLanes(d1, id1, &b1, &b2, &ix);
        _mm512_store_si512(rs_b1[r], b1);
        _mm512_store_si512(rs_b2[r], b2);
        _mm512_store_si512(rs_idx[r], ix);
        if (r < valid_rows) {
          const __m512i rid = _mm512_set1_epi32(rb + r);
          UpdateLanes(d0, rid, &c0b1, &c0b2, &c0id);
          UpdateLanes(d1, rid, &c1b1, &c1b2, &c1id);
        }
      }
      _mm512_storeu_si512(g.col_b1 + cb, c0b1);
      _mm512_storeu_si512(g.col_b1 + cb + 16, c1b1);
      _mm512_storeu_si512(g.col_b2 + cb, c0b2);
      _mm512_storeu_si512(g.col_b2 + cb + 16, c1b2);
      _mm512_storeu_si512(g.col_idx + cb, c0id);
      _mm512_storeu_si512(g.col_idx + cb + 16, c1id);
    }
    for (int r = 0; r < valid_rows; ++r) {
      ReduceLanes(rs_b1[r], rs_b2[r], rs_idx[r], 16, g.row_b1 + rb + r, g.row_b2 + rb + r,
                  g.row_idx + rb + r);
    }
  }
}

}  // namespace mvr::internal

namespace mvr::internal {

void DotsU8S8Avx512Vnni(const uint8_t* q, const int8_t* b_s8, int dim, const int32_t* cand, int n,
                        int32_t* out) {
  // dim is a multiple of 64 (checked by the caller).
  const int blocks = dim / 64;
  if (blocks == 2) {
    const __m512i q0 = _mm512_loadu_si512(q), q1 = _mm512_loadu_si512(q + 64);
    for (int c = 0; c < n; ++c) {
      const int8_t* b = b_s8 + static_cast<size_t>(cand[c]) * dim;
      __m512i acc = _mm512_dpbusd_epi32(_mm512_setzero_si512(), q0, _mm512_loadu_si512(b));
      acc = _mm512_dpbusd_epi32(acc, q1, _mm512_loadu_si512(b + 64));
      out[c] = _mm512_reduce_add_epi32(acc);
    }
    return;
  }
  for (int c = 0; c < n; ++c) {
    const int8_t* b = b_s8 + static_cast<size_t>(cand[c]) * dim;
    __m512i acc = _mm512_setzero_si512();
    for (int k = 0; k < blocks; ++k) {
      acc =
          _mm512_dpbusd_epi32(acc, _mm512_loadu_si512(q + 64 * k), _mm512_loadu_si512(b + 64 * k));
    }
    out[c] = _mm512_reduce_add_epi32(acc);
  }
}

}  // namespace mvr::internal
