// AVX2 kernels of the brute-force matcher (compiled with -mavx2 -mfma; called only when the CPU
// has them). uint8: 4 rows x 16 columns per micro-kernel, vpmaddwd on int16 pairs (exact int32
// sums). float: 4 rows x 16 columns, FMA.
#include <immintrin.h>

#include <cfloat>
#include <climits>

#include "matching/bruteforce_kernels.h"

namespace mvr::internal {
namespace {

inline void UpdateLanes(__m256i d, __m256i id, __m256i* b1, __m256i* b2, __m256i* idx) {
  const __m256i better = _mm256_cmpgt_epi32(*b1, d);
  *b2 = _mm256_min_epi32(*b2, _mm256_max_epi32(*b1, d));
  *b1 = _mm256_min_epi32(*b1, d);
  *idx = _mm256_blendv_epi8(*idx, id, better);
}

inline void UpdateLanes(__m256 d, __m256i id, __m256* b1, __m256* b2, __m256i* idx) {
  const __m256 better = _mm256_cmp_ps(d, *b1, _CMP_LT_OQ);
  *b2 = _mm256_min_ps(*b2, _mm256_max_ps(*b1, d));
  *b1 = _mm256_min_ps(*b1, d);
  *idx = _mm256_castps_si256(
      _mm256_blendv_ps(_mm256_castsi256_ps(*idx), _mm256_castsi256_ps(id), better));
}

}  // namespace

void NearestTwoU8Avx2(const U8KernelArgs& g) {
  constexpr int MR = 4;
  const int kpairs = g.k;
  const auto* rows = static_cast<const int32_t*>(g.rows);  // kpairs int32 per row
  const auto* cols = static_cast<const int16_t*>(g.cols);  // per 8 columns: kpairs * 16 int16
  const __m256i vmax = _mm256_set1_epi32(INT_MAX);
  const __m256i vneg = _mm256_set1_epi32(-1);
  const __m256i iota = _mm256_setr_epi32(0, 1, 2, 3, 4, 5, 6, 7);
  for (int j = 0; j < g.n_cols_padded; j += 8) {
    _mm256_storeu_si256(reinterpret_cast<__m256i*>(g.col_b1 + j), vmax);
    _mm256_storeu_si256(reinterpret_cast<__m256i*>(g.col_b2 + j), vmax);
    _mm256_storeu_si256(reinterpret_cast<__m256i*>(g.col_idx + j), vneg);
  }
  alignas(32) int32_t rs_b1[MR][8], rs_b2[MR][8], rs_idx[MR][8];
  for (int rb = 0; rb < g.n_rows_padded; rb += MR) {
    for (int r = 0; r < MR; ++r) {
      _mm256_store_si256(reinterpret_cast<__m256i*>(rs_b1[r]), vmax);
      _mm256_store_si256(reinterpret_cast<__m256i*>(rs_b2[r]), vmax);
      _mm256_store_si256(reinterpret_cast<__m256i*>(rs_idx[r]), vneg);
    }
    const int32_t* A = rows + static_cast<size_t>(rb) * kpairs;
    const int valid_rows = g.n_rows - rb < MR ? g.n_rows - rb : MR;
    for (int cb = 0; cb < g.n_cols_padded; cb += 16) {
      const int16_t* B0 = cols + static_cast<size_t>(cb) * kpairs * 2;
      const int16_t* B1 = B0 + static_cast<size_t>(8) * kpairs * 2;
      __m256i acc[MR][2];
#pragma GCC unroll 4
      for (int r = 0; r < MR; ++r) acc[r][0] = acc[r][1] = _mm256_setzero_si256();
      for (int kk = 0; kk < kpairs; ++kk) {
        const __m256i b0 = _mm256_loadu_si256(reinterpret_cast<const __m256i*>(B0 + 16 * kk));
        const __m256i b1 = _mm256_loadu_si256(reinterpret_cast<const __m256i*>(B1 + 16 * kk));
#pragma GCC unroll 4
        for (int r = 0; r < MR; ++r) {
          const __m256i a = _mm256_set1_epi32(A[static_cast<size_t>(r) * kpairs + kk]);
          acc[r][0] = _mm256_add_epi32(acc[r][0], _mm256_madd_epi16(b0, a));
          acc[r][1] = _mm256_add_epi32(acc[r][1], _mm256_madd_epi16(b1, a));
        }
      }
      const __m256i nb0 = _mm256_loadu_si256(reinterpret_cast<const __m256i*>(g.col_norm + cb));
      const __m256i nb1 = _mm256_loadu_si256(reinterpret_cast<const __m256i*>(g.col_norm + cb + 8));
      const __m256i id0 = _mm256_add_epi32(iota, _mm256_set1_epi32(cb));
      const __m256i id1 = _mm256_add_epi32(iota, _mm256_set1_epi32(cb + 8));
      auto ld = [](const int32_t* p) {
        return _mm256_loadu_si256(reinterpret_cast<const __m256i*>(p));
      };
      auto st = [](int32_t* p, __m256i v) {
        _mm256_storeu_si256(reinterpret_cast<__m256i*>(p), v);
      };
      __m256i c0b1 = ld(g.col_b1 + cb), c1b1 = ld(g.col_b1 + cb + 8);
      __m256i c0b2 = ld(g.col_b2 + cb), c1b2 = ld(g.col_b2 + cb + 8);
      __m256i c0id = ld(g.col_idx + cb), c1id = ld(g.col_idx + cb + 8);
#pragma GCC unroll 4
      for (int r = 0; r < MR; ++r) {
        const __m256i na = _mm256_set1_epi32(g.row_norm[rb + r]);
        const __m256i d0 =
            _mm256_sub_epi32(_mm256_add_epi32(na, nb0), _mm256_slli_epi32(acc[r][0], 1));
        const __m256i d1 =
            _mm256_sub_epi32(_mm256_add_epi32(na, nb1), _mm256_slli_epi32(acc[r][1], 1));
        __m256i b1 = ld(rs_b1[r]), b2 = ld(rs_b2[r]), ix = ld(rs_idx[r]);
        UpdateLanes(d0, id0, &b1, &b2, &ix);
        UpdateLanes(d1, id1, &b1, &b2, &ix);
        st(rs_b1[r], b1);
        st(rs_b2[r], b2);
        st(rs_idx[r], ix);
        if (r < valid_rows) {
          const __m256i rid = _mm256_set1_epi32(rb + r);
          UpdateLanes(d0, rid, &c0b1, &c0b2, &c0id);
          UpdateLanes(d1, rid, &c1b1, &c1b2, &c1id);
        }
      }
      st(g.col_b1 + cb, c0b1);
      st(g.col_b1 + cb + 8, c1b1);
      st(g.col_b2 + cb, c0b2);
      st(g.col_b2 + cb + 8, c1b2);
      st(g.col_idx + cb, c0id);
      st(g.col_idx + cb + 8, c1id);
    }
    for (int r = 0; r < valid_rows; ++r) {
      ReduceLanes(rs_b1[r], rs_b2[r], rs_idx[r], 8, g.row_b1 + rb + r, g.row_b2 + rb + r,
                  g.row_idx + rb + r);
    }
  }
}

void NearestTwoF32Avx2(const F32KernelArgs& g) {
  constexpr int MR = 4;
  const int dim = g.k;
  const __m256 vmax = _mm256_set1_ps(FLT_MAX);
  const __m256i vneg = _mm256_set1_epi32(-1);
  const __m256i iota = _mm256_setr_epi32(0, 1, 2, 3, 4, 5, 6, 7);
  for (int j = 0; j < g.n_cols_padded; j += 8) {
    _mm256_storeu_ps(g.col_b1 + j, vmax);
    _mm256_storeu_ps(g.col_b2 + j, vmax);
    _mm256_storeu_si256(reinterpret_cast<__m256i*>(g.col_idx + j), vneg);
  }
  alignas(32) float rs_b1[MR][8], rs_b2[MR][8];
  alignas(32) int32_t rs_idx[MR][8];
  for (int rb = 0; rb < g.n_rows_padded; rb += MR) {
    for (int r = 0; r < MR; ++r) {
      _mm256_store_ps(rs_b1[r], vmax);
      _mm256_store_ps(rs_b2[r], vmax);
      _mm256_store_si256(reinterpret_cast<__m256i*>(rs_idx[r]), vneg);
    }
    const float* A = g.rows + static_cast<size_t>(rb) * dim;
    const int valid_rows = g.n_rows - rb < MR ? g.n_rows - rb : MR;
    for (int cb = 0; cb < g.n_cols_padded; cb += 16) {
      const float* B0 = g.cols + static_cast<size_t>(cb) * dim;
      const float* B1 = B0 + static_cast<size_t>(8) * dim;
      __m256 acc[MR][2];
#pragma GCC unroll 4
      for (int r = 0; r < MR; ++r) acc[r][0] = acc[r][1] = _mm256_setzero_ps();
      for (int kk = 0; kk < dim; ++kk) {
        const __m256 b0 = _mm256_loadu_ps(B0 + 8 * kk);
        const __m256 b1 = _mm256_loadu_ps(B1 + 8 * kk);
#pragma GCC unroll 4
        for (int r = 0; r < MR; ++r) {
          const __m256 a = _mm256_broadcast_ss(A + static_cast<size_t>(r) * dim + kk);
          acc[r][0] = _mm256_fmadd_ps(b0, a, acc[r][0]);
          acc[r][1] = _mm256_fmadd_ps(b1, a, acc[r][1]);
        }
      }
      const __m256 nb0 = _mm256_loadu_ps(g.col_norm + cb);
      const __m256 nb1 = _mm256_loadu_ps(g.col_norm + cb + 8);
      const __m256i id0 = _mm256_add_epi32(iota, _mm256_set1_epi32(cb));
      const __m256i id1 = _mm256_add_epi32(iota, _mm256_set1_epi32(cb + 8));
      auto ldi = [](const int32_t* p) {
        return _mm256_loadu_si256(reinterpret_cast<const __m256i*>(p));
      };
      auto sti = [](int32_t* p, __m256i v) {
        _mm256_storeu_si256(reinterpret_cast<__m256i*>(p), v);
      };
      __m256 c0b1 = _mm256_loadu_ps(g.col_b1 + cb), c1b1 = _mm256_loadu_ps(g.col_b1 + cb + 8);
      __m256 c0b2 = _mm256_loadu_ps(g.col_b2 + cb), c1b2 = _mm256_loadu_ps(g.col_b2 + cb + 8);
      __m256i c0id = ldi(g.col_idx + cb), c1id = ldi(g.col_idx + cb + 8);
      const __m256 two = _mm256_set1_ps(2.f);
#pragma GCC unroll 4
      for (int r = 0; r < MR; ++r) {
        const __m256 na = _mm256_set1_ps(g.row_norm[rb + r]);
        const __m256 d0 = _mm256_fnmadd_ps(two, acc[r][0], _mm256_add_ps(na, nb0));
        const __m256 d1 = _mm256_fnmadd_ps(two, acc[r][1], _mm256_add_ps(na, nb1));
        __m256 b1 = _mm256_load_ps(rs_b1[r]), b2 = _mm256_load_ps(rs_b2[r]);
        __m256i ix = ldi(rs_idx[r]);
        UpdateLanes(d0, id0, &b1, &b2, &ix);
        UpdateLanes(d1, id1, &b1, &b2, &ix);
        _mm256_store_ps(rs_b1[r], b1);
        _mm256_store_ps(rs_b2[r], b2);
        sti(rs_idx[r], ix);
        if (r < valid_rows) {
          const __m256i rid = _mm256_set1_epi32(rb + r);
          UpdateLanes(d0, rid, &c0b1, &c0b2, &c0id);
          UpdateLanes(d1, rid, &c1b1, &c1b2, &c1id);
        }
      }
      _mm256_storeu_ps(g.col_b1 + cb, c0b1);
      _mm256_storeu_ps(g.col_b1 + cb + 8, c1b1);
      _mm256_storeu_ps(g.col_b2 + cb, c0b2);
      _mm256_storeu_ps(g.col_b2 + cb + 8, c1b2);
      sti(g.col_idx + cb, c0id);
      sti(g.col_idx + cb + 8, c1id);
    }
    for (int r = 0; r < valid_rows; ++r) {
      ReduceLanes(rs_b1[r], rs_b2[r], rs_idx[r], 8, g.row_b1 + rb + r, g.row_b2 + rb + r,
                  g.row_idx + rb + r);
    }
  }
}

}  // namespace mvr::internal
