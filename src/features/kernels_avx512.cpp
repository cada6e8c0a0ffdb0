// AVX-512 (F) builds of the separable convolutions, 16 floats per instruction (this file is
// compiled with AVX-512 F/BW/VL, see CMakeLists.txt). Each output is computed by the operations,
// in the same order, of the AVX2 vector loops (the AVX2 scalar tail of a row may round
// differently); the rest of the table is the AVX2 one. Used only when CpuHasAvx512().
#include <immintrin.h>

#include "features/kernels.h"

namespace mvr::features_internal::avx512 {
namespace {

// out[x] = w[r] c[x] + sum_k w[r + k] (lo(k)[x] + hi(k)[x]) for x in [0, n): symmetric kernels
// (w[r - k] == w[r + k]), the two taps folded before the multiply. lo(k) / hi(k) give the row of
// tap r - k / r + k.
template <typename Lo, typename Hi>
void ConvolveSymmetric(const float* c, Lo lo, Hi hi, int n, const float* w, int r, float* out) {
  int x = 0;
  for (; x + 32 <= n; x += 32) {
    const __m512 wc = _mm512_set1_ps(w[r]);
    __m512 a0 = _mm512_mul_ps(wc, _mm512_loadu_ps(c + x));
    __m512 a1 = _mm512_mul_ps(wc, _mm512_loadu_ps(c + x + 16));
    for (int k = 1; k <= r; ++k) {
      const __m512 wk = _mm512_set1_ps(w[r + k]);
      const float* l = lo(k) + x;
      const float* h = hi(k) + x;
      a0 = _mm512_fmadd_ps(wk, _mm512_add_ps(_mm512_loadu_ps(l), _mm512_loadu_ps(h)), a0);
      a1 = _mm512_fmadd_ps(wk, _mm512_add_ps(_mm512_loadu_ps(l + 16), _mm512_loadu_ps(h + 16)), a1);
    }
    _mm512_storeu_ps(out + x, a0);
    _mm512_storeu_ps(out + x + 16, a1);
  }
  for (; x < n; x += 16) {
    const __mmask16 m =
        n - x >= 16 ? static_cast<__mmask16>(0xFFFF) : static_cast<__mmask16>((1u << (n - x)) - 1);
    __m512 a0 = _mm512_mul_ps(_mm512_set1_ps(w[r]), _mm512_maskz_loadu_ps(m, c + x));
    for (int k = 1; k <= r; ++k) {
      a0 = _mm512_fmadd_ps(
          _mm512_set1_ps(w[r + k]),
          _mm512_add_ps(_mm512_maskz_loadu_ps(m, lo(k) + x), _mm512_maskz_loadu_ps(m, hi(k) + x)),
          a0);
    }
    _mm512_mask_storeu_ps(out + x, m, a0);
  }
}

void ConvolveRow(const float* in, int n, const float* w, int r, float* out) {
  const float* c = in + r;
  ConvolveSymmetric(
      c, [c](int k) { return c - k; }, [c](int k) { return c + k; }, n, w, r, out);
}

void ConvolveCols(const float* const* rows, int n, const float* w, int r, float* out) {
  ConvolveSymmetric(
      rows[r], [rows, r](int k) { return rows[r - k]; }, [rows, r](int k) { return rows[r + k]; },
      n, w, r, out);
}

}  // namespace

const Kernels& GetKernels() {
  static const Kernels k = [] {
    Kernels t = avx2::GetKernels();
    t.convolve_row = ConvolveRow;
    t.convolve_cols = ConvolveCols;
    return t;
  }();
  return k;
}

}  // namespace mvr::features_internal::avx512
