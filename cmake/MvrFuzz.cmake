# The fuzz build (MVR_BUILD_FUZZERS=ON, configured by scripts/fuzz.sh into build-fuzz/): every
# parser that takes bytes from outside gets a libFuzzer target (tests/fuzz/), built with
# AddressSanitizer and UndefinedBehaviorSanitizer. libFuzzer is part of clang's runtime only, so
# this build needs clang (CC=clang CXX=clang++); the normal build does not.
#
# Only what the targets need is built: the libraries core and io (models, PLY, PFM, feature and
# match files, images), the files of synth that read scene files (not its renderer, nor Embree),
# and the two pipeline files that hold the config and stamp readers, compiled into their targets
# (the pipeline library links every stage, and PCL through eval).
if(NOT CMAKE_CXX_COMPILER_ID MATCHES "Clang")
  message(FATAL_ERROR "MVR_BUILD_FUZZERS needs clang (libFuzzer): configure with "
                      "CC=clang CXX=clang++, or run scripts/fuzz.sh")
endif()

# Assertions stay on (no -DNDEBUG): an Eigen index assertion is a finding too.
set(CMAKE_CXX_FLAGS_RELWITHDEBINFO "-O1 -g")
# Libraries are instrumented for coverage without libFuzzer's main(); the targets link it.
add_compile_options(-fsanitize=fuzzer-no-link,address,undefined -fno-sanitize-recover=undefined
                    -fno-omit-frame-pointer)
add_link_options(-fsanitize=address,undefined)
# As in the MVR_SANITIZE build: plain malloc for Eigen, whose aligned malloc under ASan cannot be
# freed across Debian's (uninstrumented) libraries.
add_compile_definitions(EIGEN_MALLOC_ALREADY_ALIGNED=1)

find_package(Eigen3 3.4 REQUIRED NO_MODULE)
find_package(OpenCV 4 REQUIRED COMPONENTS core imgproc imgcodecs)
find_package(TBB REQUIRED)
find_package(nlohmann_json 3 REQUIRED)
find_package(fmt REQUIRED)
find_package(exiv2 REQUIRED)
find_package(SQLite3 REQUIRED)  # io writes COLMAP databases
find_package(Threads REQUIRED)

enable_testing()
add_subdirectory(src/core)
add_subdirectory(src/io)
set(scene_sources scene_loader.cpp json_reader.cpp mesh.cpp camera_paths.cpp street_scene.cpp noise.cpp
                  noise_avx2.cpp)
list(TRANSFORM scene_sources PREPEND ${PROJECT_SOURCE_DIR}/src/synth/)
add_library(mvr_synth_scene STATIC ${scene_sources})
target_include_directories(mvr_synth_scene PUBLIC ${PROJECT_SOURCE_DIR}/include
                                           PRIVATE ${PROJECT_SOURCE_DIR}/src)
target_link_libraries(mvr_synth_scene PUBLIC mvr::core mvr::io
                                      PRIVATE nlohmann_json::nlohmann_json mvr_build_flags)
set_source_files_properties(${PROJECT_SOURCE_DIR}/src/synth/noise_avx2.cpp PROPERTIES
                            COMPILE_OPTIONS "${MVR_AVX2_FLAGS}")
add_subdirectory(tests/fuzz)
