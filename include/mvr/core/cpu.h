#pragma once

#include <string>

namespace mvr {

// The instruction sets the SIMD kernels are built for (see cmake/MvrHelpers.cmake), widest last.
enum class Isa : int { kScalar = 0, kAvx2 = 1, kAvx512 = 2 };
const char* IsaName(Isa isa);                         // "scalar", "avx2", "avx512"
bool IsaFromName(const std::string& name, Isa* isa);  // the names of IsaName

// The widest instruction set this CPU runs (AVX2 = AVX2 + FMA + BMI2 + POPCNT; AVX-512 = F/BW/VL
// on top of AVX2).
Isa CpuIsa();
// The widest instruction set the kernels may use: CpuIsa(), capped by SetIsaCap() (the CLI's
// --isa) or, before any call of it, by the environment variable MVR_ISA (scalar | avx2 |
// avx512). A cap lets one machine measure and test every kernel path, and reproduce what an older
// CPU runs. A cap above what the CPU runs changes nothing.
Isa IsaInUse();
void SetIsaCap(Isa isa);
// The CPU's model name (from /proc/cpuinfo, "unknown CPU" where it cannot be read).
std::string CpuModelName();
// One line for reports and benchmark output: model, what the CPU runs, what is in use and why.
std::string CpuIsaSummary();

// Runtime checks for dispatching to the SIMD kernels; each is false above IsaInUse().
bool CpuHasAvx2();  // AVX2 + FMA + BMI2 + POPCNT
bool CpuHasAvx512bw();
bool CpuHasAvx512();        // AVX-512 F/BW/VL (and CpuHasAvx2())
bool CpuHasAvx512Popcnt();  // CpuHasAvx512() + VPOPCNTDQ
bool CpuHasAvx512Vnni();    // CpuHasAvx512() + VNNI

}  // namespace mvr
