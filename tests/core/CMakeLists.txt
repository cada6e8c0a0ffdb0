mvr_test(core_test LABELS unit DEPS mvr::core
         SOURCES camera_test.cpp rigid3_test.cpp reconstruction_test.cpp util_test.cpp cpu_test.cpp)
