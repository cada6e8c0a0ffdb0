# Tests of the mvrecon binary itself: exit codes, messages, subcommands end to end.
mvr_test(cli_test LABELS unit DEPS mvr::io mvr::synth mvr::pipeline SOURCES cli_test.cpp)
add_dependencies(cli_test mvrecon)
