#include "features/kernels.h"

#include "mvr/core/cpu.h"

namespace mvr::features_internal {

const Kernels& GetKernels(bool use_simd, bool use_avx512) {
  const bool has_avx2 = CpuHasAvx2();
  const bool has_avx512 = CpuHasAvx512();
  if (!use_simd || !has_avx2) return scalar::GetKernels();
  return use_avx512 && has_avx512 ? avx512::GetKernels() : avx2::GetKernels();
}

}  // namespace mvr::features_internal
