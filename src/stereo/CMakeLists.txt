mvr_module(stereo DEPS mvr::core mvr::io mvr::eval PRIVATE_DEPS opencv_core opencv_imgproc opencv_calib3d nlohmann_json::nlohmann_json AVX2_SOURCES sgm_avx2.cpp)
