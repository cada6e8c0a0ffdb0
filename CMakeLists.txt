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
# The Python module (tools/python, pytest tests in tests/python): on by default where pybind11 and
# Python's development files are found. Never in the sanitizer build (an ASan-instrumented
# extension does not load into Debian's uninstrumented python) nor in MVR_UNIT_TESTS_ONLY builds.
if(MVR_SANITIZE OR MVR_UNIT_TESTS_ONLY)
  set(MVR_BUILD_PYTHON_DEFAULT OFF)
else()
  set(MVR_BUILD_PYTHON_DEFAULT ON)
endif()
option(MVR_BUILD_PYTHON "Build the Python module mvrecon (pybind11) and its pytest tests"
       ${MVR_BUILD_PYTHON_DEFAULT})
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

# MPI (Open MPI from Debian: openmpi-bin, libopenmpi-dev): the same command on several processes,
# `mpirun -np N mvrecon reconstruct ...` (src/dist). Optional: on by default where MPI's C API is
# found; without it every run is one process, as with MPI and one rank.
# Off by default in the sanitizer build: its unit tests never start MPI, and Open MPI's own
# allocations would be LeakSanitizer's findings, not ours.
find_package(MPI QUIET COMPONENTS C)
if(MVR_SANITIZE OR MVR_UNIT_TESTS_ONLY)
  set(MVR_WITH_MPI_DEFAULT OFF)
else()
  set(MVR_WITH_MPI_DEFAULT ${MPI_C_FOUND})
endif()
option(MVR_WITH_MPI "Build with MPI (mpirun -np N mvrecon reconstruct ...)" ${MVR_WITH_MPI_DEFAULT})
if(MVR_WITH_MPI AND NOT MPI_C_FOUND)
  message(FATAL_ERROR "MVR_WITH_MPI=ON but MPI's C API was not found (libopenmpi-dev, "
                      "scripts/setup.sh; or -DMVR_WITH_MPI=OFF)")
endif()
message(STATUS "MPI: ${MVR_WITH_MPI}")

# METIS (libmetis-dev): the partitioned mapper's graph partitioner (sparse.partition). Optional:
# on where it is found; without it the view graph is cut in breadth-first order instead.
list(APPEND CMAKE_MODULE_PATH ${PROJECT_SOURCE_DIR}/cmake)
find_package(METIS QUIET)
option(MVR_WITH_METIS "Partition view graphs with METIS (sparse.partition)" ${METIS_FOUND})
if(MVR_WITH_METIS AND NOT METIS_FOUND)
  message(FATAL_ERROR "MVR_WITH_METIS=ON but METIS was not found (libmetis-dev, "
                      "scripts/setup.sh; or -DMVR_WITH_METIS=OFF)")
endif()
message(STATUS "METIS: ${MVR_WITH_METIS}")

# MVR_WITH_PYTHON: whether this configuration builds the module (MVR_BUILD_PYTHON, when possible).
set(MVR_WITH_PYTHON OFF)
if(MVR_BUILD_PYTHON AND (MVR_SANITIZE OR MVR_UNIT_TESTS_ONLY))
  message(STATUS "Python module: off (not built with MVR_SANITIZE or MVR_UNIT_TESTS_ONLY)")
elseif(MVR_BUILD_PYTHON)
  # FindPython (not pybind11's older own search) for the interpreter and the module headers.
  set(PYBIND11_FINDPYTHON ON)
  # Debian's python, the one with python3-numpy and python3-pytest (scripts/setup.sh), rather than
  # whichever python3 comes first in PATH (a pyenv shim, a venv); -DPython_EXECUTABLE=... overrides.
  if(NOT DEFINED Python_EXECUTABLE AND EXISTS /usr/bin/python3)
    set(Python_EXECUTABLE /usr/bin/python3)
  endif()
  find_package(Python 3 QUIET COMPONENTS Interpreter Development.Module)
  find_package(pybind11 2.10 CONFIG QUIET)
  if(Python_FOUND AND pybind11_FOUND)
    set(MVR_WITH_PYTHON ON)
    message(STATUS "Python module: on (Python ${Python_VERSION}, pybind11 ${pybind11_VERSION})")
  else()
    message(STATUS "Python module: off (needs pybind11 and Python's development files: "
                   "pybind11-dev python3-dev, see scripts/setup.sh; or -DMVR_BUILD_PYTHON=OFF)")
  endif()
endif()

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
