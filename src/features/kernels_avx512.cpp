// AVX-512 (F) builds of the separable convolutions, 16 floats per instruction (this file is
// compiled with AVX-512 F/BW/VL, see CMakeLists.txt). Each output is computed by the operations,
// in the same order, of the AVX2 vector loops (the AVX2 scalar tail of a row may round
// differently); the rest of the table is the AVX2 one. Used only when CpuHasAvx512().
#include <immintrin.h>

#include "features/kernels.h"

namespace mvr::features_internal::avx512 {
namespace {

// Symmetric kernels (w[r - k] == w[r + k]): fold the two taps before the multiply.
void ConvolveRow(const float* in, int n, const float* w, int r, float* out) {
  int x = 0;
  const float* c = in + r;
  for (; x + 32 <= n; x += 32) {
    const __m512 wc = _mm512_set1_ps(w[r]);
    __m512 a0 = _mm512_mul_ps(wc, _mm512_loadu_ps(c + x));
    __m512 a1 = _mm512_mul_ps(wc, _mm512_loadu_ps(c + x + 16));
    for (int k = 1; k <= r; ++k) {
      const __m512 wk = _mm512_set1_ps(w[r + k]);
      const float* l = c + x - k;
      const float* h = c + x + k;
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
          _mm512_add_ps(_mm512_maskz_loadu_ps(m, c + x - k), _mm512_maskz_loadu_ps(m, c + x + k)),
          a0);
    }
    _mm512_mask_storeu_ps(out + x, m, a0);
  }
}

void ConvolveCols(const float* const* rows, int n, const float* w, int r, float* out) {
  int x = 0;
  const float* c = rows[r];
  for (; x + 32 <= n; x += 32) {
    const __m512 wc = _mm512_set1_ps(w[r]);
    __m512 a0 = _mm512_mul_ps(wc, _mm512_loadu_ps(c + x));
    __m512 a1 = _mm512_mul_ps(wc, _mm512_loadu_ps(c + x + 16));
    for (int k = 1; k <= r; ++k) {
      const __m512 wk = _mm512_set1_ps(w[r + k]);
      const float* l = rows[r - k] + x;
      const float* h = rows[r + k] + x;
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
      a0 = _mm512_fmadd_ps(_mm512_set1_ps(w[r + k]),
                           _mm512_add_ps(_mm512_maskz_loadu_ps(m, rows[r - k] + x),
                                         _mm512_maskz_loadu_ps(m, rows[r + k] + x)),
                           a0);
    }
    _mm512_mask_storeu_ps(out + x, m, a0);
  }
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
