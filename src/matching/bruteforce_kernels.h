// Exact brute-force nearest-two search between two descriptor sets, blocked like a GEMM: a block
// of query rows against a block of packed train columns keeps its dot products in registers; the
// squared L2 distance is |a|^2 + |b|^2 - 2 a.b; every row keeps its best two columns and every
// column its best two rows, so one pass serves the ratio test in both directions and the mutual
// check. Internal to the matching module. The SIMD kernels (AVX2, AVX-512 VNNI) live in files
// compiled with their own flags and take plain pointers only (no Eigen across the interface).
//
// Ties: the smaller index wins; b2 is the second-smallest distance of the row (or column),
// which equals b1 when two candidates tie. Results are bit-identical across the kernels.
#pragma once

#include <cstdint>
#include <limits>
#include <vector>

namespace mvr::internal {

enum class KernelIsa { kScalar, kAvx2, kAvx512Vnni };
// The best kernel this CPU runs (checked once).
KernelIsa BestKernelIsa();
const char* KernelIsaName(KernelIsa isa);

// Nearest two per row and per column. Distances are squared L2; idx = -1 and distances at the
// maximum of the type where a set has fewer than one (two) candidates.
template <typename T>
struct NearestTwo {
  std::vector<int32_t> idx;
  std::vector<T> d1, d2;
  void Reset(int n) {
    idx.assign(n, -1);
    d1.assign(n, std::numeric_limits<T>::max());
    d2.assign(n, std::numeric_limits<T>::max());
  }
};

// uint8 descriptors, row-major, `dim` bytes each. Computes both directions. `isa` must be
// supported by the CPU.
void NearestTwoU8(const uint8_t* a, int na, const uint8_t* b, int nb, int dim, KernelIsa isa,
                  NearestTwo<int32_t>* rows, NearestTwo<int32_t>* cols);

// float descriptors, row-major.
void NearestTwoF32(const float* a, int na, const float* b, int nb, int dim, KernelIsa isa,
                   NearestTwo<float>* rows, NearestTwo<float>* cols);

// --- per-ISA kernels on packed data (bruteforce_*.cpp) -------------------------------------------
// Packed layouts (made by NearestTwoU8 / NearestTwoF32):
//  AVX-512 VNNI (u8): rows as int8 (a - 128), rows padded to a multiple of 8, k4 groups of 4 bytes
//    per row; columns packed per 16: [k4][16 columns][4 bytes] as uint8; col_normp = |b|^2 -
//    256 sum(b), padded to a multiple of 32 with a large value.
//  AVX2 (u8): rows as int32 pairs (a0 | a1 << 16), padded to a multiple of 4, k2 pairs per row;
//    columns packed per 8: [k2][8 columns][2 int16]; col_norm = |b|^2, padded to a multiple of 16.
//  AVX2 (float): rows as floats (k per row) padded to a multiple of 4; columns per 8: [k][8].
// Outputs: row results for the n_rows real rows; column state arrays (n_cols_padded each) hold
// each column's best two rows and the index of the best.
struct U8KernelArgs {
  const void* rows;
  const int32_t* row_norm;
  int n_rows;
  int n_rows_padded;
  const void* cols;
  const int32_t* col_norm;
  int n_cols;
  int n_cols_padded;
  int k;  // groups (4 bytes for VNNI, 2 bytes for AVX2)
  int32_t* row_b1;
  int32_t* row_b2;
  int32_t* row_idx;
  int32_t* col_b1;
  int32_t* col_b2;
  int32_t* col_idx;
};
void NearestTwoU8Avx512Vnni(const U8KernelArgs& args);
// out[c] = sum_k q[k] * b_s8[cand[c] * dim + k] (uint8 query, int8 rows) for c < n; dim a multiple
// of 64. The guided matcher's candidate distances (b_s8 = descriptor - 128).
void DotsU8S8Avx512Vnni(const uint8_t* q, const int8_t* b_s8, int dim, const int32_t* cand, int n,
                        int32_t* out);
void NearestTwoU8Avx2(const U8KernelArgs& args);

struct F32KernelArgs {
  const float* rows;
  const float* row_norm;
  int n_rows;
  int n_rows_padded;
  const float* cols;
  const float* col_norm;
  int n_cols;
  int n_cols_padded;
  int k;
  float* row_b1;
  float* row_b2;
  int32_t* row_idx;
  float* col_b1;
  float* col_b2;
  int32_t* col_idx;
};
void NearestTwoF32Avx2(const F32KernelArgs& args);

// Lane reduction shared by the kernels: the best two over `lanes` lane states of one row (the
// smaller index wins ties).
template <typename T>
inline void ReduceLanes(const T* b1, const T* b2, const int32_t* idx, int lanes, T* out_b1,
                        T* out_b2, int32_t* out_idx) {
  int best = -1;
  for (int l = 0; l < lanes; ++l) {
    if (idx[l] < 0) continue;
    if (best < 0 || b1[l] < b1[best] || (b1[l] == b1[best] && idx[l] < idx[best])) best = l;
  }
  if (best < 0) {
    *out_b1 = *out_b2 = std::numeric_limits<T>::max();
    *out_idx = -1;
    return;
  }
  T second = b2[best];
  for (int l = 0; l < lanes; ++l) {
    if (l != best && idx[l] >= 0 && b1[l] < second) second = b1[l];
  }
  *out_b1 = b1[best];
  *out_b2 = second;
  *out_idx = idx[best];
}

}  // namespace mvr::internal
