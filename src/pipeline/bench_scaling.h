// The scaling mode of `mvrecon bench` (internal; BenchOptions::scaling).
#pragma once

#include "mvr/pipeline/bench.h"

namespace mvr::internal {

BenchResult RunScalingBench(const BenchOptions& options);

}  // namespace mvr::internal
