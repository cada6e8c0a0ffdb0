mvr_test(pipeline_test LABELS unit
         DEPS mvr::pipeline mvr::features mvr::matching mvr::stereo mvr::synth mvr::io
              nlohmann_json::nlohmann_json
         SOURCES pipeline_test.cpp report_graphics_test.cpp features_controller_test.cpp
                 matching_controller_test.cpp stereo_controller_test.cpp workspace_test.cpp
                 bench_scaling_test.cpp stage_results_test.cpp report_view3d_test.cpp)
if(TARGET pipeline_test)
  # stage_results_test reads report.json's form through the pipeline's internal header.
  target_include_directories(pipeline_test PRIVATE ${PROJECT_SOURCE_DIR}/tests/features
                                                   ${PROJECT_SOURCE_DIR}/src/pipeline)
endif()
mvr_test(reconstruct_test LABELS accuracy DEPS mvr::pipeline mvr::io nlohmann_json::nlohmann_json
         SOURCES reconstruct_test.cpp TIMEOUT 900)
if(TARGET reconstruct_test)
  add_dependencies(reconstruct_test mvrecon)
endif()
mvr_test(colmap_compare_test LABELS colmap DEPS mvr::pipeline mvr::io nlohmann_json::nlohmann_json
         SOURCES colmap_compare_test.cpp TIMEOUT 900)
if(TARGET colmap_compare_test)
  add_dependencies(colmap_compare_test mvrecon)
endif()
mvr_test(stress_test LABELS stress DEPS mvr::pipeline SOURCES stress_test.cpp TIMEOUT 900)
mvr_test(known_poses_test LABELS unit DEPS mvr::sfm mvr::matching mvr::synth mvr::eval
         SOURCES known_poses_test.cpp)
mvr_test(bench_test LABELS accuracy DEPS mvr::io nlohmann_json::nlohmann_json
         SOURCES bench_test.cpp TIMEOUT 900)
if(TARGET bench_test)
  add_dependencies(bench_test mvrecon)
endif()
# COLMAP 4.2 (pycolmap in the venv of scripts/setup-colmap42.sh): skipped when the venv is absent.
mvr_test(colmap42_bench_test LABELS colmap DEPS mvr::io nlohmann_json::nlohmann_json
         SOURCES colmap42_bench_test.cpp TIMEOUT 300)
if(TARGET colmap42_bench_test)
  add_dependencies(colmap42_bench_test mvrecon)
endif()
# Real photographs (tests/data/tum-fr3-long-office, CC BY 4.0) through `mvrecon reconstruct`.
mvr_test(real_photos_test LABELS accuracy DEPS mvr::eval mvr::io SOURCES real_photos_test.cpp
         TIMEOUT 600)
if(TARGET real_photos_test)
  add_dependencies(real_photos_test mvrecon)
endif()
# The sparse stage's controller on synthetic workspaces, and the map command (needs the binary).
mvr_test(sparse_controller_test LABELS unit
         DEPS mvr::pipeline mvr::sfm mvr::synth mvr::io nlohmann_json::nlohmann_json exiv2lib
         SOURCES ../sfm/sfm_test_scenes.cpp sparse_controller_test.cpp)
if(TARGET sparse_controller_test)
  target_include_directories(sparse_controller_test PRIVATE ${PROJECT_SOURCE_DIR}/tests/sfm)
  add_dependencies(sparse_controller_test mvrecon)
endif()
mvr_test(stereo_controller_accuracy_test LABELS accuracy DEPS mvr::pipeline mvr::synth mvr::io
         SOURCES stereo_controller_accuracy_test.cpp TIMEOUT 1800)
mvr_test(hull_views_test LABELS unit DEPS mvr::pipeline mvr::hull mvr::io SOURCES hull_views_test.cpp)
# The hull stage's controller: rendered scenes with masks against their true object meshes
# (renders them once into build/fixtures/synth).
mvr_test(hull_accuracy_test LABELS accuracy TIMEOUT 3600 DEPS mvr::pipeline mvr::hull mvr::synth
         SOURCES hull_controller_accuracy_test.cpp)
# mvrecon export: every format read back against the model it was made from (label unit), and
# the colmap-db export mapped by COLMAP 3.8's own mapper (label colmap; skipped without colmap).
mvr_test(export_test LABELS unit DEPS mvr::pipeline mvr::sfm mvr::synth mvr::io SQLite::SQLite3
         nlohmann_json::nlohmann_json exiv2lib SOURCES ../sfm/sfm_test_scenes.cpp export_test.cpp)
if(TARGET export_test)
  target_include_directories(export_test PRIVATE ${PROJECT_SOURCE_DIR}/tests/sfm)
endif()
mvr_test(export_colmap_test LABELS colmap DEPS mvr::eval mvr::sfm mvr::synth mvr::io
         SOURCES ../sfm/sfm_test_scenes.cpp export_colmap_test.cpp TIMEOUT 600)
if(TARGET export_colmap_test)
  target_include_directories(export_colmap_test PRIVATE ${PROJECT_SOURCE_DIR}/tests/sfm)
  add_dependencies(export_colmap_test mvrecon)
endif()
# report.html in headless Chromium (skipped without Debian's chromium or libjs-three).
mvr_test(report_browser_test LABELS accuracy DEPS mvr::io SOURCES report_browser_test.cpp
         TIMEOUT 600)
if(TARGET report_browser_test)
  target_compile_definitions(report_browser_test PRIVATE MVR_THREEJS_DIR="${MVR_THREEJS_DIR}")
  add_dependencies(report_browser_test mvrecon)
endif()
