# pytest tests of the Python module (tools/python), one ctest test. They import the module from
# build/python and reconstruct datasets-synthetic/smoke.json (a few seconds).
if(NOT MVR_WITH_PYTHON)
  return()
endif()
add_test(NAME python.bindings
         COMMAND ${Python_EXECUTABLE} -m pytest -q -p no:cacheprovider ${CMAKE_CURRENT_SOURCE_DIR}
         WORKING_DIRECTORY ${CMAKE_BINARY_DIR})
set_tests_properties(python.bindings PROPERTIES LABELS unit TIMEOUT 600
  ENVIRONMENT "PYTHONPATH=${CMAKE_BINARY_DIR}/python;MVR_SOURCE_DIR=${PROJECT_SOURCE_DIR};PYTHONDONTWRITEBYTECODE=1")
