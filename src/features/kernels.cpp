#include "features/kernels.h"

#include "mvr/core/cpu.h"

namespace mvr::features_internal {

const Kernels& GetKernels(bool use_simd) {
  static const bool has_avx2 = CpuHasAvx2();
  return use_simd && has_avx2 ? avx2::GetKernels() : scalar::GetKernels();
}

}  // namespace mvr::features_internal
