cmake_minimum_required(VERSION 3.22)
# C is enabled too: VTK's CMake config (pulled in by PCL) fails on its MPI target without it.
project(mvrecon VERSION 0.1.0 LANGUAGES C CXX)

set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)
set(CMAKE_POSITION_INDEPENDENT_CODE ON)
if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()

option(MVR_BUILD_TESTS "Build the GoogleTest suites (ctest labels unit, accuracy, colmap, stress)" ON)
option(MVR_BUILD_BENCHMARKS "Build the Google Benchmark kernels" ON)
option(MVR_UNIT_TESTS_ONLY "Build only the tests labelled unit (the sanitizer build)" OFF)
option(MVR_SANITIZE "Build with AddressSanitizer + UndefinedBehaviorSanitizer" OFF)
option(MVR_WERROR "Treat compiler warnings as errors" OFF)
option(MVR_CCACHE "Use ccache when it is installed" ON)
option(MVR_BUILD_FUZZERS "Build only the libFuzzer targets of the parsers (clang; scripts/fuzz.sh)" OFF)

include(GNUInstallDirs)
include(cmake/MvrHelpers.cmake)
mvr_setup_build()

# The fuzz build is a build of its own (build-fuzz/, scripts/fuzz.sh): the libraries that hold the
# parsers of outside bytes and one libFuzzer target per parser, nothing else. It needs none of the
# heavy dependencies below (PCL, Ceres, ...).
if(MVR_BUILD_FUZZERS)
  include(cmake/MvrFuzz.cmake)
  return()
endif()

# --- dependencies (all Debian 12 packages, see scripts/setup.sh and README) -------------------
find_package(Eigen3 3.4 REQUIRED NO_MODULE)
find_package(OpenCV 4 REQUIRED COMPONENTS core imgproc imgcodecs features2d calib3d)
find_package(Ceres 2.1 REQUIRED)
find_package(opengv REQUIRED)
find_package(flann REQUIRED)
find_package(PCL 1.13 REQUIRED COMPONENTS common kdtree search)
find_package(embree 3 REQUIRED)
find_package(TBB REQUIRED)
find_package(CLI11 REQUIRED)
find_package(nlohmann_json 3 REQUIRED)
find_package(fmt REQUIRED)
find_package(exiv2 REQUIRED)
# SQLite: COLMAP's database.db, read (COLMAP's features and matches as peers of ours) and written
# (the colmap-db export).
find_package(SQLite3 REQUIRED)
find_package(Threads REQUIRED)
mvr_import_pcl()

if(MVR_BUILD_TESTS)
  find_package(GTest REQUIRED)
  enable_testing()
endif()
if(MVR_BUILD_BENCHMARKS)
  find_package(benchmark REQUIRED)
endif()

add_subdirectory(src)
add_subdirectory(tools)
include(cmake/MvrInstall.cmake)
if(MVR_BUILD_TESTS)
  add_subdirectory(tests)
endif()
if(MVR_BUILD_BENCHMARKS)
  add_subdirectory(benchmarks)
endif()
