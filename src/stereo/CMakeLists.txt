mvr_module(stereo DEPS mvr::core mvr::io mvr::eval PRIVATE_DEPS opencv_core opencv_imgproc opencv_calib3d nlohmann_json::nlohmann_json AVX2_SOURCES sgm_avx2.cpp)
# The AVX-512 kernels also use VPOPCNTDQ (checked at run time by mvr::CpuHasAvx512Popcnt()).
set_source_files_properties(sgm_avx512.cpp PROPERTIES COMPILE_OPTIONS
                            "${MVR_AVX2_FLAGS};-mavx512f;-mavx512bw;-mavx512vl;-mavx512vpopcntdq")
