mvr_test(sfm_test LABELS unit DEPS mvr::sfm mvr::synth Ceres::ceres nlohmann_json::nlohmann_json exiv2lib
         SOURCES sfm_test_scenes.cpp tracks_test.cpp bundle_adjustment_test.cpp triangulator_test.cpp
                 registration_test.cpp loop_closure_test.cpp mapper_test.cpp
                 global_mapper_test.cpp triplet_adjustment_test.cpp focal_estimation_test.cpp
                 partitioned_mapper_test.cpp)
# The cost-function tests include the module's private Ceres header.
target_include_directories(sfm_test PRIVATE ${PROJECT_SOURCE_DIR}/src)
add_dependencies(sfm_test mvrecon)
mvr_test(sfm_accuracy_test LABELS accuracy DEPS mvr::sfm mvr::synth Ceres::ceres TIMEOUT 1800
         SOURCES sfm_test_scenes.cpp sfm_accuracy_test.cpp)
mvr_test(sfm_colmap_test LABELS colmap DEPS mvr::sfm mvr::synth Ceres::ceres
         SOURCES sfm_test_scenes.cpp sfm_colmap_test.cpp)
if(TARGET sfm_colmap_test)
  add_dependencies(sfm_colmap_test mvrecon)
endif()
