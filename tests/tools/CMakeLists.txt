# Tests of the mvrecon binary itself: exit codes, messages, subcommands end to end.
mvr_test(cli_test LABELS unit DEPS mvr::io mvr::synth mvr::pipeline SOURCES cli_test.cpp)
add_dependencies(cli_test mvrecon)
# Faults through the binary (label fault): a workspace in use, stale locks, a user's folder as
# --out, outputs that cannot be written, damaged outputs of finished stages (seconds each); SIGKILL
# at twenty points of a whole run, each resumed (a few minutes); a full tmpfs in each stage and
# read-only places (mounts: as root, else skipped).
mvr_test(fault_test LABELS fault DEPS mvr::io mvr::pipeline SOURCES fault_test.cpp TIMEOUT 900)
if(TARGET fault_test)  # not in the sanitizer build, which builds the unit tests only
  add_dependencies(fault_test mvrecon)
endif()
