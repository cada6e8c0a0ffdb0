mvr_test(matching_test LABELS unit DEPS mvr::matching mvr::synth mvr::io
         SOURCES descriptor_matcher_test.cpp two_view_geometry_test.cpp matching_test.cpp)
target_include_directories(matching_test PRIVATE ${PROJECT_SOURCE_DIR}/src)
