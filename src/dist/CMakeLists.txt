# <mpi.h> is included by communicator.cpp only; with MVR_WITH_MPI=OFF the same interface has one
# process and calls nothing.
if(MVR_WITH_MPI)
  mvr_module(dist DEPS mvr::core PRIVATE_DEPS MPI::MPI_C)
  target_compile_definitions(mvr_dist PRIVATE MVR_WITH_MPI=1)
else()
  mvr_module(dist DEPS mvr::core)
endif()
