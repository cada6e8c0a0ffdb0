#!/usr/bin/env bash
# Installs what is missing, builds mvrecon (Release) and runs the main job on the default scene.
set -euo pipefail
cd "$(dirname "$0")/.."
./scripts/setup.sh
./scripts/build.sh build -DMVR_BUILD_TESTS=OFF
exec ./build/bin/mvrecon reconstruct datasets-synthetic/default.json --out out/default \
  --config datasets-synthetic/default.config.json "$@"
