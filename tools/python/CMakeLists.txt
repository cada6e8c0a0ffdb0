# The Python module mvrecon, a thin layer over the library like the mvrecon binary:
#   PYTHONPATH=build/python python3 -c "import mvrecon"
# NO_EXTRAS: no link-time optimisation or stripping (the libraries it links are not built for LTO).
pybind11_add_module(mvrecon_python NO_EXTRAS mvrecon_module.cpp)
target_link_libraries(mvrecon_python PRIVATE
  mvr::pipeline
  mvr::matching
  mvr::features
  mvr::eval
  mvr::io
  mvr::core
  opencv_imgproc
  mvr_build_flags)
set_target_properties(mvrecon_python PROPERTIES OUTPUT_NAME mvrecon
                      LIBRARY_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/python)
