// The main() of every Google benchmark binary: Google Benchmark's own flags, plus
//   --isa=scalar|avx2|avx512   the widest kernel path to use (as MVR_ISA; see mvr/core/cpu.h),
// and the CPU and the kernel path in use written into the benchmark context (the header of the
// console output, "context" in --benchmark_format=json), so that every figure names where it ran.
#include <benchmark/benchmark.h>

#include <cstdio>
#include <cstring>
#include <string>
#include <vector>

#include "mvr/core/cpu.h"

int main(int argc, char** argv) {
  std::vector<char*> rest;
  for (int i = 0; i < argc; ++i) {
    if (i > 0 && std::strncmp(argv[i], "--isa=", 6) == 0) {
      mvr::Isa isa;
      if (!mvr::IsaFromName(argv[i] + 6, &isa)) {
        std::fprintf(stderr, "error: --isa: '%s' is not one of scalar, avx2, avx512\n",
                     argv[i] + 6);
        return 2;
      }
      mvr::SetIsaCap(isa);
      continue;
    }
    rest.push_back(argv[i]);
  }
  int n = static_cast<int>(rest.size());
  rest.push_back(nullptr);
  benchmark::Initialize(&n, rest.data());
  if (benchmark::ReportUnrecognizedArguments(n, rest.data())) return 1;
  benchmark::AddCustomContext("mvr_cpu", mvr::CpuIsaSummary());
  benchmark::AddCustomContext("mvr_isa", mvr::IsaName(mvr::IsaInUse()));
  benchmark::RunSpecifiedBenchmarks();
  benchmark::Shutdown();
  return 0;
}
