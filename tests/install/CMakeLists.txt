# The install and the package config, tried as a user would: install this build into a fresh
# prefix, build tests/install/downstream/ against it with find_package(mvrecon CONFIG REQUIRED),
# run it. Labelled accuracy (it configures and compiles a project, well beyond a unit test's
# time), so the sanitizer build (unit tests only) leaves it out.
if(MVR_UNIT_TESTS_ONLY)
  return()
endif()
find_program(MVR_INSTALL_TEST_CCACHE ccache)
# With the Python module built, the test also imports it from the prefix and calls it.
set(mvr_install_python "")
if(MVR_WITH_PYTHON)
  set(mvr_install_python -DMVR_PYTHON=${Python_EXECUTABLE}
                         -DMVR_PYTHON_INSTALL_DIR=${MVR_PYTHON_INSTALL_DIR})
endif()
add_test(NAME Install.DownstreamProjectFindsAndLinksMvrecon
         COMMAND ${CMAKE_COMMAND} -DMVR_BUILD_DIR=${PROJECT_BINARY_DIR}
                 -DMVR_DOWNSTREAM_SOURCE=${CMAKE_CURRENT_SOURCE_DIR}/downstream
                 -DMVR_WORK_DIR=${CMAKE_CURRENT_BINARY_DIR}/work
                 -DMVR_GENERATOR=${CMAKE_GENERATOR}
                 -DMVR_CXX_COMPILER=${CMAKE_CXX_COMPILER} -DMVR_C_COMPILER=${CMAKE_C_COMPILER}
                 -DMVR_CCACHE=${MVR_INSTALL_TEST_CCACHE} ${mvr_install_python}
                 -P ${CMAKE_CURRENT_SOURCE_DIR}/run_downstream.cmake)
set_tests_properties(Install.DownstreamProjectFindsAndLinksMvrecon PROPERTIES LABELS accuracy
                     TIMEOUT 900)
