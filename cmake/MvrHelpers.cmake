# Helpers that make a module, a test or a benchmark one line each.
#
#   mvr_module(<name> [DEPS <public deps>...] [PRIVATE_DEPS <private deps>...]
#              [AVX2_SOURCES <files compiled with -mavx2 -mfma>...]
#              [AVX512_SOURCES <files compiled with AVX-512 F/BW/VL/VNNI>...])
#     Library mvr_<name> (alias mvr::<name>) from src/<name>/*.cpp, public headers in
#     include/mvr/<name>/. Only the files listed in AVX2_SOURCES get AVX2 code generation (and
#     those in AVX512_SOURCES AVX-512 code generation); they must be called through a runtime
#     check (mvr::CpuHasAvx2(), or a check of the AVX-512 features they use) and should not pass
#     Eigen objects across their interface (so the rest of the program keeps Eigen's default ABI,
#     which is the one Debian's Ceres and PCL were built with).
#
#   mvr_test(<name> LABELS <labels...> SOURCES <files...> DEPS <targets...> [TIMEOUT <s>])
#     A GoogleTest binary; every TEST in it becomes one ctest test carrying the labels.
#
#   mvr_benchmark(<name> SOURCES <files...> DEPS <targets...>)
#     A Google Benchmark binary in build/benchmarks/.

macro(mvr_setup_build)
  if(MVR_CCACHE)
    find_program(MVR_CCACHE_PROGRAM ccache)
    if(MVR_CCACHE_PROGRAM)
      set(CMAKE_C_COMPILER_LAUNCHER ${MVR_CCACHE_PROGRAM})
      set(CMAKE_CXX_COMPILER_LAUNCHER ${MVR_CCACHE_PROGRAM})
    endif()
  endif()
  add_library(mvr_build_flags INTERFACE)
  target_compile_options(mvr_build_flags INTERFACE -Wall -Wextra -Wno-unused-parameter
                                                   -Wnon-virtual-dtor -Wno-sign-compare)
  if(MVR_WERROR)
    target_compile_options(mvr_build_flags INTERFACE -Werror)
  endif()
  if(MVR_SANITIZE)
    add_compile_options(-fsanitize=address,undefined -fno-omit-frame-pointer
                        -fno-sanitize-recover=undefined)
    add_link_options(-fsanitize=address,undefined)
    # Under ASan, Eigen switches to its own aligned malloc, which makes memory allocated by
    # Eigen inside Debian's OpenGV / Ceres / PCL (built without ASan) unfreeable by our code and
    # vice versa. glibc's and ASan's malloc are both 16-byte aligned, so keep plain malloc.
    add_compile_definitions(EIGEN_MALLOC_ALREADY_ALIGNED=1)
  endif()
  # Release builds keep assertions of internal invariants (MVR_CHECK) but drop assert().
  set(CMAKE_CXX_FLAGS_RELEASE "-O3 -DNDEBUG")
  set(CMAKE_CXX_FLAGS_RELWITHDEBINFO "-O2 -g -DNDEBUG")
  set(MVR_AVX2_FLAGS -mavx2 -mfma -mbmi2 -mpopcnt)
  set(MVR_AVX512_FLAGS ${MVR_AVX2_FLAGS} -mavx512f -mavx512bw -mavx512vl -mavx512vnni)
endmacro()

# PCL's variables (include dirs, definitions) are wrapped in one interface target so that only
# the few modules that link it see its headers. The target is an imported one, made from PCL's
# variables of whoever configures (cmake/mvreconPclTarget.cmake): the installed package config
# makes it again from the downstream project's find_dependency(PCL), so that the exported link
# interface names it instead of copying this machine's PCL paths into the install.
macro(mvr_import_pcl)
  include(${PROJECT_SOURCE_DIR}/cmake/mvreconPclTarget.cmake)
endmacro()

function(mvr_module name)
  cmake_parse_arguments(ARG "" "" "DEPS;PRIVATE_DEPS;AVX2_SOURCES;AVX512_SOURCES" ${ARGN})
  file(GLOB srcs CONFIGURE_DEPENDS ${PROJECT_SOURCE_DIR}/src/${name}/*.cpp)
  file(GLOB hdrs CONFIGURE_DEPENDS ${PROJECT_SOURCE_DIR}/include/mvr/${name}/*.h)
  add_library(mvr_${name} STATIC ${srcs} ${hdrs})
  add_library(mvr::${name} ALIAS mvr_${name})
  # Installed and exported as mvr::<name> (cmake/MvrInstall.cmake); the headers are found below
  # the install prefix's include/ there.
  set_target_properties(mvr_${name} PROPERTIES EXPORT_NAME ${name})
  set_property(GLOBAL APPEND PROPERTY MVR_MODULE_TARGETS mvr_${name})
  target_include_directories(mvr_${name} PUBLIC $<BUILD_INTERFACE:${PROJECT_SOURCE_DIR}/include>
                                                $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>
                                         PRIVATE ${PROJECT_SOURCE_DIR}/src)
  # The warning flags are the build's own business: not part of the installed link interface.
  target_link_libraries(mvr_${name} PUBLIC ${ARG_DEPS}
                        PRIVATE $<BUILD_INTERFACE:mvr_build_flags> ${ARG_PRIVATE_DEPS})
  foreach(f ${ARG_AVX2_SOURCES})
    set_source_files_properties(${PROJECT_SOURCE_DIR}/src/${name}/${f} PROPERTIES COMPILE_OPTIONS
                                "${MVR_AVX2_FLAGS}")
  endforeach()
  foreach(f ${ARG_AVX512_SOURCES})
    set_source_files_properties(${PROJECT_SOURCE_DIR}/src/${name}/${f} PROPERTIES COMPILE_OPTIONS
                                "${MVR_AVX512_FLAGS}")
  endforeach()
endfunction()

function(mvr_test name)
  cmake_parse_arguments(ARG "" "TIMEOUT" "LABELS;SOURCES;DEPS" ${ARGN})
  # The sanitizer build runs the unit tests only: it need not compile the others.
  if(MVR_UNIT_TESTS_ONLY AND NOT "unit" IN_LIST ARG_LABELS)
    return()
  endif()
  add_executable(${name} ${ARG_SOURCES})
  target_link_libraries(${name} PRIVATE ${ARG_DEPS} mvr_test_support GTest::gtest GTest::gmock
                                        mvr_build_flags)
  if(NOT ARG_TIMEOUT)
    set(ARG_TIMEOUT 600)
  endif()
  include(GoogleTest)
  gtest_discover_tests(${name} DISCOVERY_MODE PRE_TEST
                       PROPERTIES LABELS "${ARG_LABELS}" TIMEOUT ${ARG_TIMEOUT}
                       WORKING_DIRECTORY ${CMAKE_BINARY_DIR})
endfunction()

# Runs the tests of an mvr_test target that match `filter` again with the SIMD kernels capped at
# `isa` (the environment variable MVR_ISA, mvr/core/cpu.h), as "<test>.<isa>" with the unit
# label: every kernel path is tested on a machine that has a wider one.
function(mvr_test_isa name isa filter)
  if(NOT TARGET ${name})
    return()
  endif()
  gtest_discover_tests(${name} DISCOVERY_MODE PRE_TEST TEST_SUFFIX ".${isa}" TEST_FILTER "${filter}"
                       PROPERTIES LABELS unit TIMEOUT 600 ENVIRONMENT "MVR_ISA=${isa}"
                       WORKING_DIRECTORY ${CMAKE_BINARY_DIR})
endfunction()

function(mvr_benchmark name)
  cmake_parse_arguments(ARG "" "" "SOURCES;DEPS" ${ARGN})
  add_executable(${name} ${ARG_SOURCES} ${PROJECT_SOURCE_DIR}/benchmarks/bench_main.cpp)
  target_link_libraries(${name} PRIVATE ${ARG_DEPS} mvr::core benchmark::benchmark mvr_build_flags)
  set_target_properties(${name} PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/benchmarks)
endfunction()
