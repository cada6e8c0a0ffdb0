# Test binaries, one per module and label (unit, accuracy, colmap, stress, fault, mpi):
#   ctest -L unit        fast checks of every module (also run under MVR_SANITIZE)
#   ctest -L accuracy    end-to-end accuracy on rendered scenes against ground truth
#   ctest -L colmap      interoperability with / comparison against COLMAP 3.8
#   ctest -L stress      numerical stability sweeps
#   ctest -L fault       the binary under faults: locks, user folders, write failures, damage
#   ctest -L mpi         the same command on several MPI ranks (mpirun; skipped without MPI)
add_library(mvr_test_support STATIC support/test_support.cpp)
target_include_directories(mvr_test_support PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/support)
target_link_libraries(mvr_test_support PUBLIC mvr::core GTest::gtest PRIVATE mvr_build_flags)
target_compile_definitions(mvr_test_support PRIVATE
  MVR_SOURCE_DIR="${PROJECT_SOURCE_DIR}" MVR_BINARY_DIR="${PROJECT_BINARY_DIR}")

# Every folder with a CMakeLists.txt is a module's tests (one binary per module and label).
file(GLOB MVR_TEST_DIRS LIST_DIRECTORIES true ${CMAKE_CURRENT_SOURCE_DIR}/*)
foreach(dir ${MVR_TEST_DIRS})
  # tests/fuzz is the fuzz build's (cmake/MvrFuzz.cmake), not a module's unit tests.
  if(IS_DIRECTORY ${dir} AND EXISTS ${dir}/CMakeLists.txt AND NOT dir MATCHES "/fuzz$")
    add_subdirectory(${dir})
  endif()
endforeach()
