# synth_test: fast checks on tiny analytic scenes and the smoke scene (unit).
# synth_accuracy_test: ground truth of every scene of the suite (accuracy; renders them once into
# build/fixtures/synth).
add_library(mvr_synth_gt_checks STATIC gt_checks.cpp)
target_link_libraries(mvr_synth_gt_checks PUBLIC mvr::synth mvr::io PRIVATE mvr_build_flags
                                                 nlohmann_json::nlohmann_json)
mvr_test(synth_test LABELS unit DEPS mvr::synth mvr_synth_gt_checks nlohmann_json::nlohmann_json
         SOURCES mesh_test.cpp scene_test.cpp render_test.cpp)
# The noise kernels are tested directly (internal header).
target_include_directories(synth_test PRIVATE ${PROJECT_SOURCE_DIR}/src)
add_dependencies(synth_test mvrecon)
mvr_test(synth_accuracy_test LABELS accuracy TIMEOUT 3600
         DEPS mvr::synth mvr_synth_gt_checks nlohmann_json::nlohmann_json
         SOURCES scene_suite_test.cpp)
