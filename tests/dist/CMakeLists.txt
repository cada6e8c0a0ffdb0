# The same command on several MPI ranks (label mpi): mpirun --oversubscribe -np 3 against -np 1 on
# the smoke scene, and a rank killed mid-stage then the command again. They skip (GTEST_SKIP)
# when the build has no MPI or mpirun is missing.
mvr_test(mpi_test LABELS mpi DEPS mvr::dist mvr::io mvr::pipeline SOURCES mpi_test.cpp TIMEOUT 300)
if(TARGET mpi_test)
  add_dependencies(mpi_test mvrecon)
endif()
mvr_test(launcher_test LABELS unit DEPS mvr::dist SOURCES launcher_test.cpp)
