// The AVX-512 build of the SIMD kernels (sgm_simd.inc): vpopcnt Hamming weights, 32 registers.
#define MVR_SGM_KERNELS Avx512Kernels
#include "stereo/sgm_simd.inc"
