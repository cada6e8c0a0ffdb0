// The instruction-set cap: every kernel family dispatches through the CpuHas* checks, so capping
// them is what lets one machine run (and test, and benchmark) the scalar and AVX2 paths.
#include <gtest/gtest.h>

#include <algorithm>

#include "mvr/core/cpu.h"

namespace mvr {
namespace {

// Restores the cap a test changed (tests of other suites run in the same process).
struct CapGuard {
  Isa before = IsaInUse();
  ~CapGuard() { SetIsaCap(before == CpuIsa() ? Isa::kAvx512 : before); }
};

TEST(Cpu, IsaNamesRoundTripAndUnknownNamesAreRefused) {
  for (Isa isa : {Isa::kScalar, Isa::kAvx2, Isa::kAvx512}) {
    Isa back = Isa::kScalar;
    ASSERT_TRUE(IsaFromName(IsaName(isa), &back)) << IsaName(isa);
    EXPECT_EQ(back, isa);
  }
  Isa untouched = Isa::kAvx2;
  EXPECT_FALSE(IsaFromName("sse2", &untouched));
  EXPECT_FALSE(IsaFromName("AVX2", &untouched));
  EXPECT_EQ(untouched, Isa::kAvx2);
}

TEST(Cpu, ACapTurnsOffEveryWiderKernelPathAndNeverWidensTheCpu) {
  CapGuard guard;
  SetIsaCap(Isa::kScalar);
  EXPECT_EQ(IsaInUse(), Isa::kScalar);
  EXPECT_FALSE(CpuHasAvx2());
  EXPECT_FALSE(CpuHasAvx512());
  EXPECT_FALSE(CpuHasAvx512bw());
  EXPECT_FALSE(CpuHasAvx512Popcnt());
  EXPECT_FALSE(CpuHasAvx512Vnni());
  EXPECT_NE(CpuIsaSummary().find("kernels: scalar"), std::string::npos) << CpuIsaSummary();

  SetIsaCap(Isa::kAvx2);
  EXPECT_EQ(CpuHasAvx2(), CpuIsa() != Isa::kScalar);
  EXPECT_FALSE(CpuHasAvx512());
  EXPECT_FALSE(CpuHasAvx512Popcnt());
  EXPECT_EQ(static_cast<int>(IsaInUse()), std::min(static_cast<int>(CpuIsa()), 1));

  // A cap above the CPU changes nothing.
  SetIsaCap(Isa::kAvx512);
  EXPECT_EQ(IsaInUse(), CpuIsa());
  EXPECT_EQ(CpuHasAvx512(), CpuIsa() == Isa::kAvx512);
  EXPECT_EQ(CpuIsaSummary().find("(--isa)"), std::string::npos) << CpuIsaSummary();
}

}  // namespace
}  // namespace mvr
