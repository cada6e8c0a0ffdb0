mvr_test(stereo_test LABELS unit DEPS mvr::stereo SOURCES sgm_test.cpp)
