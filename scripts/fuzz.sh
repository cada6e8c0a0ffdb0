#!/usr/bin/env bash
# Builds the libFuzzer targets (one per parser of outside bytes, tests/fuzz/) in build-fuzz/ with
# clang, ASan and UBSan, and runs each for a bounded time from its committed seeds
# (tests/fuzz/corpus/NAME/) plus what earlier runs found (build-fuzz/fuzz/corpus/NAME/).
# Usage: scripts/fuzz.sh [SECONDS_PER_TARGET]   (default 30; e.g. 300 for a longer search)
# Prints per target the executions, coverage (libFuzzer's cov and ft) and crashes; exits non-zero
# when any target crashed (the input is in build-fuzz/fuzz/crashes/; rerun it with
# build-fuzz/bin/fuzz_NAME FILE). Runs MVR_JOBS (default: all cores) targets at a time.
set -euo pipefail
cd "$(dirname "$0")/.."
SECONDS_PER_TARGET=${1:-30}
JOBS=${MVR_JOBS:-$(nproc)}
BUILD_DIR=build-fuzz
start=$(date +%s)
# As scripts/build.sh: ccache keyed on paths relative to the checkout, so every clone shares it.
export CCACHE_BASEDIR="$PWD"
export CCACHE_NOHASHDIR=1
CC=clang CXX=clang++ cmake -S . -B "$BUILD_DIR" -G Ninja -DCMAKE_BUILD_TYPE=RelWithDebInfo \
  -DMVR_BUILD_FUZZERS=ON -DMVR_FUZZ_SECONDS="$SECONDS_PER_TARGET" >/dev/null
cmake --build "$BUILD_DIR" -j "$JOBS"
built=$(date +%s)
rm -f "$BUILD_DIR"/fuzz/*.summary
rc=0
(cd "$BUILD_DIR" && ctest -L fuzz -j "$JOBS" --no-tests=error --output-on-failure) || rc=$?
echo "== fuzz: ${SECONDS_PER_TARGET} s per target (build $((built - start)) s, runs $(( $(date +%s) - built )) s)"
cat "$BUILD_DIR"/fuzz/*.summary 2>/dev/null || true
exit $rc
