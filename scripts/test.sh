#!/usr/bin/env bash
# Installs what is missing, builds, and runs the whole test suite:
#   1. Release build, every ctest label (unit, accuracy, colmap, stress, fault, mpi);
#   2. ASan+UBSan build, the unit tests;
#   3. clang-format check of every C++ file;
#   4. the fuzz build (clang, libFuzzer): every parser's fuzz target for MVR_FUZZ_SECONDS seconds
#      (default 20; 0 skips it), scripts/fuzz.sh.
# Usage: scripts/test.sh [--no-sanitize] [ctest args...]
set -euo pipefail
cd "$(dirname "$0")/.."
SANITIZE=1
if [ "${1:-}" = "--no-sanitize" ]; then SANITIZE=0; shift; fi
JOBS=$(nproc)
start=$(date +%s)

./scripts/setup.sh
# COLMAP 4.2 (pycolmap from PyPI, in its own venv) for the tests labelled colmap; without it
# those tests skip with the reason, and the rest of the suite runs.
./scripts/setup-colmap42.sh >/dev/null || echo "test.sh: COLMAP 4.2 venv unavailable: its tests will skip"

echo "== format check"
bad=$(git ls-files '*.cpp' '*.h' | xargs clang-format --dry-run -Werror 2>&1 | grep -c "error:" || true)
if [ "$bad" != "0" ]; then
  git ls-files '*.cpp' '*.h' | xargs clang-format --dry-run -Werror 2>&1 | head -20
  echo "clang-format: $bad places differ (run: git ls-files '*.cpp' '*.h' | xargs clang-format -i)"
  exit 1
fi

echo "== release build"
# Tests and benchmarks are asked for explicitly: scripts/run.sh configures the same build/ with
# MVR_BUILD_TESTS=OFF, and the CMake cache would otherwise keep that and build no test at all.
./scripts/build.sh build -DMVR_BUILD_TESTS=ON -DMVR_BUILD_BENCHMARKS=ON
echo "== tests (all labels)"
# --no-tests=error: a build that produced no test (or a label that selects none) is a failure,
# not a green run.
(cd build && ctest -j "$JOBS" --no-tests=error --output-on-failure --timeout 900 "$@")

if [ "$SANITIZE" = 1 ]; then
  echo "== sanitizer build (ASan + UBSan)"
  MVR_BUILD_TYPE=RelWithDebInfo ./scripts/build.sh build-asan -DMVR_SANITIZE=ON -DMVR_BUILD_TESTS=ON \
     -DMVR_BUILD_BENCHMARKS=OFF -DMVR_UNIT_TESTS_ONLY=ON
  echo "== unit tests under sanitizers"
  (cd build-asan && ASAN_OPTIONS=detect_leaks=1 UBSAN_OPTIONS=print_stacktrace=1 \
     ctest -j "$JOBS" -L unit --no-tests=error --output-on-failure --timeout 900)
fi
FUZZ_SECONDS=${MVR_FUZZ_SECONDS:-20}
if [ "$FUZZ_SECONDS" != 0 ]; then
  echo "== fuzz build and a bounded run of every fuzz target (ctest -L fuzz)"
  ./scripts/fuzz.sh "$FUZZ_SECONDS"
fi
echo "== all tests passed in $(( $(date +%s) - start )) s"
