// The AVX2 build of the SIMD kernels (sgm_simd.inc).
#define MVR_SGM_KERNELS Avx2Kernels
#include "stereo/sgm_simd.inc"
