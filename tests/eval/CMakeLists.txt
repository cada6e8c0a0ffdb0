mvr_test(eval_test LABELS unit DEPS mvr::eval mvr::synth SOURCES pose_metrics_test.cpp)
