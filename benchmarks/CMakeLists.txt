# Google Benchmark kernels (build/benchmarks/). Speed is measured here and by `mvrecon bench`,
# never by timed tests. Build Release for numbers.
mvr_benchmark(bench_core SOURCES core_bench.cpp DEPS mvr::core)
mvr_benchmark(bench_hull SOURCES hull_bench.cpp DEPS mvr::hull)
