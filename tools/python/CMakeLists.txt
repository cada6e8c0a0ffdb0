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
# `cmake --install`: the module into P/lib/python3/dist-packages/ (Debian's folder for modules of
# any Python 3; the file name carries the ABI tag), found with PYTHONPATH=P/lib/python3/dist-packages
# or on sys.path already for P=/usr. -DMVR_PYTHON_INSTALL_DIR=... puts it elsewhere under P.
set(MVR_PYTHON_INSTALL_DIR "lib/python3/dist-packages" CACHE STRING
    "Where `cmake --install` puts the Python module, relative to the prefix")
install(TARGETS mvrecon_python LIBRARY DESTINATION ${MVR_PYTHON_INSTALL_DIR})
