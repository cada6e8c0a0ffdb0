mvr_module(matching DEPS mvr::core mvr::io mvr::estimators mvr::eval mvr::features
           PRIVATE_DEPS flann::flann_cpp nlohmann_json::nlohmann_json fmt::fmt
           AVX2_SOURCES bruteforce_avx2.cpp AVX512_SOURCES bruteforce_avx512.cpp)
