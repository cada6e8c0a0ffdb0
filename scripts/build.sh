#!/usr/bin/env bash
# Configures and builds mvrecon. Usage: scripts/build.sh [BUILD_DIR] [extra cmake args...]
# Default: build/ in Release (the build type for every number we report).
set -euo pipefail
cd "$(dirname "$0")/.."
BUILD_DIR=${1:-build}
shift || true
JOBS=${MVR_JOBS:-$(nproc)}
# ccache: hash paths relative to the checkout (and not the build folder), so that every clone of
# the project - CI's included - shares one cache.
export CCACHE_BASEDIR="$PWD"
export CCACHE_NOHASHDIR=1
cmake -S . -B "$BUILD_DIR" -G Ninja -DCMAKE_BUILD_TYPE=${MVR_BUILD_TYPE:-Release} "$@"
cmake --build "$BUILD_DIR" -j "$JOBS"
