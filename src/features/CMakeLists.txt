mvr_module(features DEPS mvr::core mvr::io mvr::eval PRIVATE_DEPS opencv_core opencv_features2d opencv_imgproc nlohmann_json::nlohmann_json AVX2_SOURCES kernels_avx2.cpp)
