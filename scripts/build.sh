#!/usr/bin/env bash
# Configures and builds mvrecon. Usage: scripts/build.sh [BUILD_DIR] [extra cmake args...]
# Default: build/ in Release (the build type for every number we report).
set -euo pipefail
cd "$(dirname "$0")/.."
BUILD_DIR=${1:-build}
shift || true
JOBS=${MVR_JOBS:-$(nproc)}
cmake -S . -B "$BUILD_DIR" -G Ninja -DCMAKE_BUILD_TYPE=${MVR_BUILD_TYPE:-Release} "$@"
cmake --build "$BUILD_DIR" -j "$JOBS"
