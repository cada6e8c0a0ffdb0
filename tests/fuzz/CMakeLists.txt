# libFuzzer targets, one per parser of outside bytes (cmake/MvrFuzz.cmake; only in the fuzz build).
#
#   mvr_fuzzer(<name> SOURCES <files...> DEPS <targets...> MAX_LEN <bytes>)
#     Target fuzz_<name> from fuzz_<name>.cpp and the SOURCES, and a ctest test fuzz.<name>
#     (label fuzz) that runs it for MVR_FUZZ_SECONDS on the seeds of corpus/<name>/ (new inputs
#     go to build-fuzz/fuzz/corpus/<name>/, crashes to build-fuzz/fuzz/crashes/).
set(MVR_FUZZ_SECONDS 30 CACHE STRING "Seconds each fuzz target runs under ctest -L fuzz")
set(MVR_FUZZ_RSS_LIMIT_MB 2048 CACHE STRING "libFuzzer -rss_limit_mb of each target")
set(MVR_FUZZ_MALLOC_LIMIT_MB 512 CACHE STRING "libFuzzer -malloc_limit_mb: a larger allocation is a finding")

function(mvr_fuzzer name)
  cmake_parse_arguments(ARG "" "MAX_LEN" "SOURCES;DEPS" ${ARGN})
  add_executable(fuzz_${name} fuzz_${name}.cpp ${ARG_SOURCES})
  target_include_directories(fuzz_${name} PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}
                                                  ${PROJECT_SOURCE_DIR}/src)
  target_link_libraries(fuzz_${name} PRIVATE ${ARG_DEPS} mvr_build_flags)
  target_link_options(fuzz_${name} PRIVATE -fsanitize=fuzzer,address,undefined)
  set_target_properties(fuzz_${name} PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/bin)
  file(MAKE_DIRECTORY ${CMAKE_BINARY_DIR}/fuzz/corpus/${name} ${CMAKE_BINARY_DIR}/fuzz/crashes)
  add_test(NAME fuzz.${name}
           COMMAND ${PROJECT_SOURCE_DIR}/tests/fuzz/run_fuzzer.sh $<TARGET_FILE:fuzz_${name}>
                   ${PROJECT_SOURCE_DIR}/tests/fuzz/corpus/${name} ${CMAKE_BINARY_DIR}/fuzz
                   ${MVR_FUZZ_SECONDS} ${ARG_MAX_LEN} ${MVR_FUZZ_RSS_LIMIT_MB}
                   ${MVR_FUZZ_MALLOC_LIMIT_MB})
  math(EXPR timeout "${MVR_FUZZ_SECONDS} + 120")
  set_tests_properties(fuzz.${name} PROPERTIES LABELS fuzz TIMEOUT ${timeout})
endfunction()

mvr_fuzzer(colmap_text DEPS mvr::io MAX_LEN 16384)
mvr_fuzzer(colmap_binary DEPS mvr::io MAX_LEN 16384)
mvr_fuzzer(ply DEPS mvr::io MAX_LEN 16384)
mvr_fuzzer(pfm DEPS mvr::io MAX_LEN 8192)
mvr_fuzzer(feature_file DEPS mvr::io MAX_LEN 16384)
mvr_fuzzer(match_file DEPS mvr::io MAX_LEN 16384)
mvr_fuzzer(image DEPS mvr::io MAX_LEN 32768)
mvr_fuzzer(scene DEPS mvr_synth_scene MAX_LEN 16384)
# The config and stamp readers are pipeline files that need only core, io and the JSON library;
# the pipeline library itself links every stage (and PCL through eval).
mvr_fuzzer(config SOURCES ${PROJECT_SOURCE_DIR}/src/pipeline/option_table.cpp
           DEPS mvr::core nlohmann_json::nlohmann_json MAX_LEN 4096)
mvr_fuzzer(stamp SOURCES ${PROJECT_SOURCE_DIR}/src/pipeline/stage.cpp
                         ${PROJECT_SOURCE_DIR}/src/pipeline/stage_results.cpp
           DEPS mvr::io nlohmann_json::nlohmann_json fmt::fmt MAX_LEN 4096)

# The seed writer (not a fuzz target): build-fuzz/bin/fuzz_make_seeds tests/fuzz/corpus
add_executable(fuzz_make_seeds make_seeds.cpp ${PROJECT_SOURCE_DIR}/src/pipeline/stage.cpp
                               ${PROJECT_SOURCE_DIR}/src/pipeline/stage_results.cpp)
target_link_libraries(fuzz_make_seeds PRIVATE mvr::io nlohmann_json::nlohmann_json fmt::fmt
                                              mvr_build_flags)
set_target_properties(fuzz_make_seeds PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/bin)
