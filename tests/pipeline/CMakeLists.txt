mvr_test(pipeline_test LABELS unit DEPS mvr::pipeline SOURCES pipeline_test.cpp report_graphics_test.cpp)
