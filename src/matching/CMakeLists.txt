mvr_module(matching DEPS mvr::core mvr::estimators
           PRIVATE_DEPS flann::flann_cpp TBB::tbb
           AVX2_SOURCES bruteforce_avx2.cpp AVX512_SOURCES bruteforce_avx512.cpp)
