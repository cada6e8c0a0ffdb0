mvr_test(matching_test LABELS unit DEPS mvr::matching mvr::synth mvr::io
         SOURCES descriptor_matcher_test.cpp two_view_geometry_test.cpp matching_test.cpp)
target_include_directories(matching_test PRIVATE ${PROJECT_SOURCE_DIR}/src)
mvr_test(matching_stress_test LABELS stress DEPS mvr::matching SOURCES two_view_stress_test.cpp
         TIMEOUT 1800)
