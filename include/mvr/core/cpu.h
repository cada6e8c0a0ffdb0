#pragma once

namespace mvr {

// Runtime CPU feature checks, for dispatching to the AVX2 kernels (see cmake/MvrHelpers.cmake).
bool CpuHasAvx2();  // AVX2 + FMA + BMI2 + POPCNT
bool CpuHasAvx512bw();
bool CpuHasAvx512();        // AVX-512 F/BW/VL (and CpuHasAvx2())
bool CpuHasAvx512Popcnt();  // CpuHasAvx512() + VPOPCNTDQ

}  // namespace mvr
