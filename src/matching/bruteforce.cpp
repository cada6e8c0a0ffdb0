// Packing and dispatch of the brute-force kernels, and the scalar reference kernel.
#include <algorithm>
#include <cstring>

#include "matching/bruteforce_kernels.h"
#include "mvr/core/cpu.h"
#include "mvr/core/error.h"

namespace mvr::internal {
namespace {

// Padding columns get this squared norm: far from any real distance (< 2^25 for 128-byte
// descriptors), and no int32 overflow when added to a real norm.
constexpr int32_t kPadNormU8 = 1 << 30;
constexpr int32_t kRealLimitU8 = 1 << 29;
constexpr float kPadNormF32 = 1e30f;
constexpr float kRealLimitF32 = 1e29f;

inline int RoundUp(int x, int m) {
  return (x + m - 1) / m * m;
}

// Maps padded results (padding columns or distances of padding) back to "none".
template <typename T>
void CleanUp(T limit, int n, int n_other, NearestTwo<T>* r) {
  for (int i = 0; i < n; ++i) {
    if (r->idx[i] >= n_other || r->d1[i] >= limit) {
      r->idx[i] = -1;
      r->d1[i] = std::numeric_limits<T>::max();
    }
    if (r->d2[i] >= limit) r->d2[i] = std::numeric_limits<T>::max();
  }
}

template <typename T>
inline void Update(T d, int32_t id, T* b1, T* b2, int32_t* idx) {
  if (d < *b1) {
    *b2 = *b1;
    *b1 = d;
    *idx = id;
  } else if (d < *b2) {
    *b2 = d;
  }
}

// Reference kernel: the same results as the SIMD kernels, one distance at a time.
template <typename T, typename Acc>
void NearestTwoScalar(const T* a, int na, const T* b, int nb, int dim, NearestTwo<Acc>* rows,
                      NearestTwo<Acc>* cols) {
  std::vector<Acc> norm_b(nb);
  for (int j = 0; j < nb; ++j) {
    Acc s = 0;
    for (int k = 0; k < dim; ++k) s += Acc(b[size_t(j) * dim + k]) * Acc(b[size_t(j) * dim + k]);
    norm_b[j] = s;
  }
  for (int i = 0; i < na; ++i) {
    const T* ai = a + size_t(i) * dim;
    Acc norm_a = 0;
    for (int k = 0; k < dim; ++k) norm_a += Acc(ai[k]) * Acc(ai[k]);
    for (int j = 0; j < nb; ++j) {
      const T* bj = b + size_t(j) * dim;
      Acc dot = 0;
      for (int k = 0; k < dim; ++k) dot += Acc(ai[k]) * Acc(bj[k]);
      const Acc d = norm_a + norm_b[j] - 2 * dot;
      Update(d, j, &rows->d1[i], &rows->d2[i], &rows->idx[i]);
      Update(d, i, &cols->d1[j], &cols->d2[j], &cols->idx[j]);
    }
  }
}

}  // namespace

KernelIsa BestKernelIsa() {
  return CpuHasAvx512Vnni() ? KernelIsa::kAvx512Vnni
         : CpuHasAvx2()     ? KernelIsa::kAvx2
                            : KernelIsa::kScalar;
}

const char* KernelIsaName(KernelIsa isa) {
  switch (isa) {
    case KernelIsa::kScalar:
      return "scalar";
    case KernelIsa::kAvx2:
      return "avx2";
    case KernelIsa::kAvx512Vnni:
      return "avx512-vnni";
  }
  return "unknown";
}

void NearestTwoU8(const uint8_t* a, int na, const uint8_t* b, int nb, int dim, KernelIsa isa,
                  NearestTwo<int32_t>* rows, NearestTwo<int32_t>* cols) {
  rows->Reset(na);
  cols->Reset(nb);
  if (na == 0 || nb == 0 || dim == 0) return;
  MVR_CHECK(dim <= 4096);  // keeps every int32 sum exact
  if (isa == KernelIsa::kAvx512Vnni && !CpuHasAvx512Vnni()) isa = KernelIsa::kScalar;
  if (isa == KernelIsa::kAvx2 && !CpuHasAvx2()) isa = KernelIsa::kScalar;
  if (isa == KernelIsa::kScalar) {
    NearestTwoScalar<uint8_t, int32_t>(a, na, b, nb, dim, rows, cols);
    return;
  }
  const bool vnni = isa == KernelIsa::kAvx512Vnni;
  const int group = vnni ? 4 : 2;       // bytes per dot-product step
  const int col_block = vnni ? 16 : 8;  // columns per packed block (one register)
  const int row_pad = vnni ? 8 : 4;     // rows per micro-kernel
  const int col_pad = 2 * col_block;    // columns per micro-kernel
  const int k = (dim + group - 1) / group;
  const int kb = k * group;  // padded bytes per descriptor
  const int na_pad = RoundUp(na, row_pad), nb_pad = RoundUp(nb, col_pad);

  std::vector<int32_t> row_norm(na_pad, 0), col_norm(nb_pad, kPadNormU8);
  for (int i = 0; i < na; ++i) {
    int32_t s = 0;
    for (int d = 0; d < dim; ++d) s += int32_t(a[size_t(i) * dim + d]) * a[size_t(i) * dim + d];
    row_norm[i] = s;
  }
  for (int j = 0; j < nb; ++j) {
    int32_t s = 0, sum = 0;
    for (int d = 0; d < dim; ++d) {
      const int32_t v = b[size_t(j) * dim + d];
      s += v * v;
      sum += v;
    }
    col_norm[j] = vnni ? s - 256 * sum : s;
  }
  std::vector<uint8_t> rows_packed, cols_packed(size_t(nb_pad) * kb, 0);
  if (vnni) {
    // Rows as int8 (a - 128); padded bytes 0 - 128 meet zero column bytes.
    rows_packed.assign(size_t(na_pad) * kb, static_cast<uint8_t>(-128));
    for (int i = 0; i < na; ++i) {
      for (int d = 0; d < dim; ++d) {
        rows_packed[size_t(i) * kb + d] = static_cast<uint8_t>(int(a[size_t(i) * dim + d]) - 128);
      }
    }
    // Columns per 16: [k4][16][4].
    for (int j = 0; j < nb; ++j) {
      const int blk = j / 16, lane = j % 16;
      uint8_t* base = cols_packed.data() + size_t(blk) * 16 * kb;
      for (int d = 0; d < dim; ++d) {
        base[(d / 4) * 64 + lane * 4 + d % 4] = b[size_t(j) * dim + d];
      }
    }
  } else {
    // Rows as int16 pairs; columns per 8: [k2][8][2] int16.
    rows_packed.assign(size_t(na_pad) * kb * 2, 0);
    auto* r16 = reinterpret_cast<int16_t*>(rows_packed.data());
    for (int i = 0; i < na; ++i)
      for (int d = 0; d < dim; ++d) r16[size_t(i) * kb + d] = a[size_t(i) * dim + d];
    cols_packed.assign(size_t(nb_pad) * kb * 2, 0);
    auto* c16 = reinterpret_cast<int16_t*>(cols_packed.data());
    for (int j = 0; j < nb; ++j) {
      const int blk = j / 8, lane = j % 8;
      int16_t* base = c16 + size_t(blk) * 8 * kb;
      for (int d = 0; d < dim; ++d) base[(d / 2) * 16 + lane * 2 + d % 2] = b[size_t(j) * dim + d];
    }
  }
  std::vector<int32_t> col_b1(nb_pad), col_b2(nb_pad), col_idx(nb_pad);
  U8KernelArgs args{rows_packed.data(),
                    row_norm.data(),
                    na,
                    na_pad,
                    cols_packed.data(),
                    col_norm.data(),
                    nb,
                    nb_pad,
                    k,
                    rows->d1.data(),
                    rows->d2.data(),
                    rows->idx.data(),
                    col_b1.data(),
                    col_b2.data(),
                    col_idx.data()};
  if (vnni) {
    NearestTwoU8Avx512Vnni(args);
  } else {
    NearestTwoU8Avx2(args);
  }
  std::copy_n(col_b1.begin(), nb, cols->d1.begin());
  std::copy_n(col_b2.begin(), nb, cols->d2.begin());
  std::copy_n(col_idx.begin(), nb, cols->idx.begin());
  CleanUp(kRealLimitU8, na, nb, rows);
  CleanUp(kRealLimitU8, nb, na, cols);
}

void NearestTwoF32(const float* a, int na, const float* b, int nb, int dim, KernelIsa isa,
                   NearestTwo<float>* rows, NearestTwo<float>* cols) {
  rows->Reset(na);
  cols->Reset(nb);
  if (na == 0 || nb == 0 || dim == 0) return;
  if (isa != KernelIsa::kScalar && !CpuHasAvx2()) isa = KernelIsa::kScalar;
  if (isa == KernelIsa::kScalar) {
    NearestTwoScalar<float, float>(a, na, b, nb, dim, rows, cols);
    return;
  }
  const int na_pad = RoundUp(na, 4), nb_pad = RoundUp(nb, 16);
  std::vector<float> row_norm(na_pad, 0.f), col_norm(nb_pad, kPadNormF32);
  std::vector<float> rows_packed(size_t(na_pad) * dim, 0.f), cols_packed(size_t(nb_pad) * dim, 0.f);
  for (int i = 0; i < na; ++i) {
    float s = 0;
    for (int d = 0; d < dim; ++d) {
      const float v = a[size_t(i) * dim + d];
      s += v * v;
      rows_packed[size_t(i) * dim + d] = v;
    }
    row_norm[i] = s;
  }
  for (int j = 0; j < nb; ++j) {
    float s = 0;
    const int blk = j / 8, lane = j % 8;
    float* base = cols_packed.data() + size_t(blk) * 8 * dim;
    for (int d = 0; d < dim; ++d) {
      const float v = b[size_t(j) * dim + d];
      s += v * v;
      base[d * 8 + lane] = v;
    }
    col_norm[j] = s;
  }
  std::vector<float> col_b1(nb_pad), col_b2(nb_pad);
  std::vector<int32_t> col_idx(nb_pad);
  F32KernelArgs args{rows_packed.data(),
                     row_norm.data(),
                     na,
                     na_pad,
                     cols_packed.data(),
                     col_norm.data(),
                     nb,
                     nb_pad,
                     dim,
                     rows->d1.data(),
                     rows->d2.data(),
                     rows->idx.data(),
                     col_b1.data(),
                     col_b2.data(),
                     col_idx.data()};
  NearestTwoF32Avx2(args);
  std::copy_n(col_b1.begin(), nb, cols->d1.begin());
  std::copy_n(col_b2.begin(), nb, cols->d2.begin());
  std::copy_n(col_idx.begin(), nb, cols->idx.begin());
  CleanUp(kRealLimitF32, na, nb, rows);
  CleanUp(kRealLimitF32, nb, na, cols);
}

}  // namespace mvr::internal
