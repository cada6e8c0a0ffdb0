#include "mvr/core/cpu.h"

#include <atomic>
#include <cstdlib>
#include <fstream>

#include "mvr/core/logging.h"

namespace mvr {
namespace {

struct Hardware {
  bool avx2 = false, avx512 = false, avx512bw = false, vpopcnt = false, vnni = false;
};

const Hardware& Hw() {
  static const Hardware hw = [] {
    Hardware h;
    h.avx2 = __builtin_cpu_supports("avx2") && __builtin_cpu_supports("fma") &&
             __builtin_cpu_supports("bmi2") && __builtin_cpu_supports("popcnt");
    h.avx512bw = __builtin_cpu_supports("avx512bw") && __builtin_cpu_supports("avx512f");
    h.avx512 = h.avx2 && h.avx512bw && __builtin_cpu_supports("avx512vl");
    h.vpopcnt = h.avx512 && __builtin_cpu_supports("avx512vpopcntdq");
    h.vnni = h.avx512 && __builtin_cpu_supports("avx512vnni");
    return h;
  }();
  return hw;
}

// -1: not set yet (the environment decides on first use).
std::atomic<int> g_cap{-1};

// Where the cap came from, for CpuIsaSummary.
std::atomic<int> g_cap_source{0};  // 0 none, 1 MVR_ISA, 2 SetIsaCap

Isa Cap() {
  int cap = g_cap.load(std::memory_order_relaxed);
  if (cap >= 0) return static_cast<Isa>(cap);
  int from_env = static_cast<int>(Isa::kAvx512);
  const char* env = std::getenv("MVR_ISA");
  if (env != nullptr && *env != '\0') {
    Isa isa;
    if (IsaFromName(env, &isa)) {
      from_env = static_cast<int>(isa);
      g_cap_source.store(1);
    } else {
      LogWarning("MVR_ISA={} is not one of scalar, avx2, avx512: ignored", env);
    }
  }
  int expected = -1;
  g_cap.compare_exchange_strong(expected, from_env);
  return static_cast<Isa>(g_cap.load());
}

bool Allowed(Isa isa) {
  return static_cast<int>(Cap()) >= static_cast<int>(isa);
}

}  // namespace

const char* IsaName(Isa isa) {
  switch (isa) {
    case Isa::kScalar:
      return "scalar";
    case Isa::kAvx2:
      return "avx2";
    case Isa::kAvx512:
      return "avx512";
  }
  return "unknown";
}

bool IsaFromName(const std::string& name, Isa* isa) {
  for (Isa i : {Isa::kScalar, Isa::kAvx2, Isa::kAvx512}) {
    if (name == IsaName(i)) {
      *isa = i;
      return true;
    }
  }
  return false;
}

Isa CpuIsa() {
  return Hw().avx512 ? Isa::kAvx512 : Hw().avx2 ? Isa::kAvx2 : Isa::kScalar;
}

Isa IsaInUse() {
  const Isa cpu = CpuIsa(), cap = Cap();
  return static_cast<int>(cap) < static_cast<int>(cpu) ? cap : cpu;
}

void SetIsaCap(Isa isa) {
  g_cap.store(static_cast<int>(isa));
  g_cap_source.store(2);
}

std::string CpuModelName() {
  std::ifstream in("/proc/cpuinfo");
  std::string line;
  while (std::getline(in, line)) {
    if (line.rfind("model name", 0) != 0) continue;
    const size_t colon = line.find(':');
    if (colon == std::string::npos) break;
    size_t b = line.find_first_not_of(" \t", colon + 1);
    return b == std::string::npos ? std::string("unknown CPU") : line.substr(b);
  }
  return "unknown CPU";
}

std::string CpuIsaSummary() {
  std::string s = CpuModelName() + ", runs " + IsaName(CpuIsa());
  if (Hw().vpopcnt) s += "+vpopcntdq";
  if (Hw().vnni) s += "+vnni";
  s += std::string(", kernels: ") + IsaName(IsaInUse());
  const int source = g_cap_source.load();
  if (IsaInUse() != CpuIsa()) s += source == 1 ? " (MVR_ISA)" : " (--isa)";
  return s;
}

bool CpuHasAvx2() {
  return Hw().avx2 && Allowed(Isa::kAvx2);
}
bool CpuHasAvx512bw() {
  return Hw().avx512bw && Allowed(Isa::kAvx512);
}
bool CpuHasAvx512() {
  return Hw().avx512 && Allowed(Isa::kAvx512);
}
bool CpuHasAvx512Popcnt() {
  return Hw().vpopcnt && Allowed(Isa::kAvx512);
}
bool CpuHasAvx512Vnni() {
  return Hw().vnni && Allowed(Isa::kAvx512);
}

}  // namespace mvr
