mvr_module(synth DEPS mvr::core mvr::io PRIVATE_DEPS embree nlohmann_json::nlohmann_json
           AVX2_SOURCES noise_avx2.cpp)
