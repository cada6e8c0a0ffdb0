mvr_test(matching_test LABELS unit DEPS mvr::matching mvr::synth mvr::io
         SOURCES descriptor_matcher_test.cpp two_view_geometry_test.cpp matching_test.cpp
                 debug_image_test.cpp)
target_include_directories(matching_test PRIVATE ${PROJECT_SOURCE_DIR}/src)
mvr_test(matching_stress_test LABELS stress DEPS mvr::matching SOURCES two_view_stress_test.cpp
         TIMEOUT 1800)
mvr_test(matching_cli_test LABELS unit DEPS mvr::matching mvr::synth mvr::io
         SOURCES match_cli_test.cpp)
add_dependencies(matching_cli_test mvrecon)
mvr_test(matching_colmap_test LABELS colmap DEPS mvr::pipeline mvr::matching mvr::synth mvr::io
         SOURCES colmap_match_test.cpp)
# The same tests on the narrower kernel paths.
mvr_test_isa(matching_test avx2 "BruteForceKernels.*:DescriptorMatcher.*")
mvr_test_isa(matching_test scalar "BruteForceKernels.*:DescriptorMatcher.*")
