mvr_module(features DEPS mvr::core mvr::io mvr::eval
           PRIVATE_DEPS opencv_core opencv_features2d opencv_imgproc
                        nlohmann_json::nlohmann_json
           AVX2_SOURCES kernels_avx2.cpp)
# AVX-512 F/BW/VL only (checked at run time by mvr::CpuHasAvx512()).
set_source_files_properties(kernels_avx512.cpp PROPERTIES COMPILE_OPTIONS
                            "${MVR_AVX2_FLAGS};-mavx512f;-mavx512bw;-mavx512vl")
