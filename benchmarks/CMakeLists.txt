# Google Benchmark kernels (build/benchmarks/). Speed is measured here and by `mvrecon bench`,
# never by timed tests. Build Release for numbers.
mvr_benchmark(bench_core SOURCES core_bench.cpp DEPS mvr::core)
mvr_benchmark(bench_features SOURCES features_bench.cpp DEPS mvr::features mvr::io)
mvr_benchmark(bench_synth SOURCES synth_bench.cpp DEPS mvr::synth)
target_include_directories(bench_synth PRIVATE ${PROJECT_SOURCE_DIR}/src)  # internal kernels
mvr_benchmark(bench_stereo SOURCES stereo_bench.cpp DEPS mvr::stereo mvr::eval mvr::io)
mvr_benchmark(bench_hull SOURCES hull_bench.cpp DEPS mvr::hull)
mvr_benchmark(bench_matching SOURCES matching_bench.cpp
              DEPS mvr::matching mvr::synth mvr::pipeline opencv_core opencv_features2d)
target_include_directories(bench_matching PRIVATE ${PROJECT_SOURCE_DIR}/src)
mvr_benchmark(bench_sfm SOURCES sfm_bench.cpp ../tests/sfm/sfm_test_scenes.cpp
              DEPS mvr::sfm mvr::synth mvr::eval)
