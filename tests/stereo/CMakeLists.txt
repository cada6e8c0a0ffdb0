mvr_test(stereo_test LABELS unit DEPS mvr::stereo mvr::eval mvr::io
         SOURCES sgm_test.cpp rectification_test.cpp pipeline_test.cpp stereo_metrics_test.cpp)
target_link_libraries(stereo_test PRIVATE nlohmann_json::nlohmann_json)
mvr_test(stereo_cli_test LABELS unit DEPS mvr::stereo mvr::io SOURCES stereo_cli_test.cpp)
target_link_libraries(stereo_cli_test PRIVATE nlohmann_json::nlohmann_json)
add_dependencies(stereo_cli_test mvrecon)
mvr_test(stereo_accuracy_test LABELS accuracy DEPS mvr::pipeline mvr::stereo mvr::synth mvr::io
         SOURCES stereo_accuracy_test.cpp TIMEOUT 1800)
# The same tests on the narrower kernel paths.
mvr_test_isa(stereo_test avx2 "*")
mvr_test_isa(stereo_test scalar "*")
