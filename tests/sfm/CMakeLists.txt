mvr_test(sfm_test LABELS unit DEPS mvr::sfm mvr::synth Ceres::ceres
         SOURCES sfm_test_scenes.cpp mapper_test.cpp oracle_debug_test.cpp)
