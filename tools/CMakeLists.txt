# The mvrecon binary: option parsing and one library call per subcommand.
file(GLOB MVR_TOOL_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)
add_executable(mvrecon ${MVR_TOOL_SOURCES})
target_link_libraries(mvrecon PRIVATE
  mvr::pipeline
  mvr::stereo
  mvr::sfm
  mvr::matching
  mvr::features
  mvr::hull
  mvr::synth
  mvr::eval
  mvr::io
  mvr::dist
  mvr::core
  CLI11::CLI11
  nlohmann_json::nlohmann_json
  mvr_build_flags)
set_target_properties(mvrecon PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/bin)

# The Python module mvrecon: build/python/mvrecon*.so (top-level CMakeLists.txt decides).
if(MVR_WITH_PYTHON)
  add_subdirectory(python)
endif()
