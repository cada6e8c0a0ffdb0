// AVX2 version of GradientNoise for 8 points at once (compiled with -mavx2; called only when
// CpuHasAvx2()). Performs the same IEEE operations in the same order as the scalar code (no fused
// multiply-adds), so both give
// bit-identical results. GCC would otherwise fuse the multiplies and adds of these intrinsics
// under -mfma, hence the pragma.
#pragma GCC optimize("fp-contract=off")
#include <immintrin.h>

#include <cstdint>

namespace mvr::synth {
namespace {

inline __m256i Fmix8(__m256i h) {
  h = _mm256_xor_si256(h, _mm256_srli_epi32(h, 16));
  h = _mm256_mullo_epi32(h, _mm256_set1_epi32(static_cast<int>(0x85ebca6bu)));
  h = _mm256_xor_si256(h, _mm256_srli_epi32(h, 13));
  h = _mm256_mullo_epi32(h, _mm256_set1_epi32(static_cast<int>(0xc2b2ae35u)));
  h = _mm256_xor_si256(h, _mm256_srli_epi32(h, 16));
  return h;
}

inline __m256 Fade8(__m256 t) {
  // t * t * t * (t * (t * 6 - 15) + 10), evaluated left to right like the scalar code.
  const __m256 inner = _mm256_add_ps(
      _mm256_mul_ps(t,
                    _mm256_sub_ps(_mm256_mul_ps(t, _mm256_set1_ps(6.0f)), _mm256_set1_ps(15.0f))),
      _mm256_set1_ps(10.0f));
  return _mm256_mul_ps(_mm256_mul_ps(_mm256_mul_ps(t, t), t), inner);
}

inline __m256 Grad8(__m256i h, __m256 x, __m256 y, __m256 z) {
  h = _mm256_and_si256(h, _mm256_set1_epi32(15));
  const __m256i lt8 = _mm256_cmpgt_epi32(_mm256_set1_epi32(8), h);
  const __m256i lt4 = _mm256_cmpgt_epi32(_mm256_set1_epi32(4), h);
  const __m256i is12or14 = _mm256_or_si256(_mm256_cmpeq_epi32(h, _mm256_set1_epi32(12)),
                                           _mm256_cmpeq_epi32(h, _mm256_set1_epi32(14)));
  const __m256 u = _mm256_blendv_ps(y, x, _mm256_castsi256_ps(lt8));
  const __m256 v = _mm256_blendv_ps(_mm256_blendv_ps(z, x, _mm256_castsi256_ps(is12or14)), y,
                                    _mm256_castsi256_ps(lt4));
  // Negate by flipping the sign bit where bit 0 (u) / bit 1 (v) is set.
  const __m256i bit0 = _mm256_slli_epi32(_mm256_and_si256(h, _mm256_set1_epi32(1)), 31);
  const __m256i bit1 = _mm256_slli_epi32(_mm256_and_si256(h, _mm256_set1_epi32(2)), 30);
  const __m256 su = _mm256_xor_ps(u, _mm256_castsi256_ps(bit0));
  const __m256 sv = _mm256_xor_ps(v, _mm256_castsi256_ps(bit1));
  return _mm256_add_ps(su, sv);
}

inline __m256 Lerp8(__m256 a, __m256 b, __m256 t) {
  return _mm256_add_ps(a, _mm256_mul_ps(t, _mm256_sub_ps(b, a)));
}

}  // namespace

void GradientNoise8Avx2(const float* px, const float* py, const float* pz, const uint32_t* seeds,
                        float* out) {
  const __m256 x = _mm256_loadu_ps(px), y = _mm256_loadu_ps(py), z = _mm256_loadu_ps(pz);
  const __m256i seed = _mm256_loadu_si256(reinterpret_cast<const __m256i*>(seeds));
  const __m256 fx = _mm256_floor_ps(x), fy = _mm256_floor_ps(y), fz = _mm256_floor_ps(z);
  const __m256i ix = _mm256_cvttps_epi32(fx), iy = _mm256_cvttps_epi32(fy),
                iz = _mm256_cvttps_epi32(fz);
  const __m256 dx = _mm256_sub_ps(x, fx), dy = _mm256_sub_ps(y, fy), dz = _mm256_sub_ps(z, fz);
  const __m256i px_ = _mm256_set1_epi32(static_cast<int>(0x8da6b343u));
  const __m256i py_ = _mm256_set1_epi32(static_cast<int>(0xd8163841u));
  const __m256i pz_ = _mm256_set1_epi32(static_cast<int>(0xcb1ab31fu));
  const __m256i hx0 = _mm256_mullo_epi32(ix, px_), hx1 = _mm256_add_epi32(hx0, px_);
  const __m256i hy0 = _mm256_mullo_epi32(iy, py_), hy1 = _mm256_add_epi32(hy0, py_);
  const __m256i hz0 = _mm256_xor_si256(_mm256_mullo_epi32(iz, pz_), seed);
  const __m256i hz1 =
      _mm256_xor_si256(_mm256_mullo_epi32(_mm256_add_epi32(iz, _mm256_set1_epi32(1)), pz_), seed);
  const __m256 u = Fade8(dx), v = Fade8(dy), w = Fade8(dz);
  const __m256 one = _mm256_set1_ps(1.0f);
  const __m256 dx1 = _mm256_sub_ps(dx, one), dy1 = _mm256_sub_ps(dy, one),
               dz1 = _mm256_sub_ps(dz, one);
  auto corner = [&](__m256i hx, __m256i hy, __m256i hz, __m256 gx, __m256 gy, __m256 gz) {
    return Grad8(Fmix8(_mm256_xor_si256(_mm256_xor_si256(hx, hy), hz)), gx, gy, gz);
  };
  const __m256 n000 = corner(hx0, hy0, hz0, dx, dy, dz);
  const __m256 n100 = corner(hx1, hy0, hz0, dx1, dy, dz);
  const __m256 n010 = corner(hx0, hy1, hz0, dx, dy1, dz);
  const __m256 n110 = corner(hx1, hy1, hz0, dx1, dy1, dz);
  const __m256 n001 = corner(hx0, hy0, hz1, dx, dy, dz1);
  const __m256 n101 = corner(hx1, hy0, hz1, dx1, dy, dz1);
  const __m256 n011 = corner(hx0, hy1, hz1, dx, dy1, dz1);
  const __m256 n111 = corner(hx1, hy1, hz1, dx1, dy1, dz1);
  const __m256 x00 = Lerp8(n000, n100, u), x10 = Lerp8(n010, n110, u);
  const __m256 x01 = Lerp8(n001, n101, u), x11 = Lerp8(n011, n111, u);
  _mm256_storeu_ps(out, Lerp8(Lerp8(x00, x10, v), Lerp8(x01, x11, v), w));
}

}  // namespace mvr::synth
