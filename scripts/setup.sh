#!/usr/bin/env bash
# Installs every build and test dependency of mvrecon from Debian 12's packages.
# Idempotent and non-interactive: packages already present are left alone, and apt is
# only called when something is missing. Nothing is downloaded from anywhere else.
set -euo pipefail

PACKAGES=(
  # toolchain
  build-essential cmake ninja-build ccache pkg-config clang-format git
  # the fuzz build (scripts/fuzz.sh): libFuzzer exists only for clang; Debian 12's clang is 14,
  # whose libFuzzer and sanitizer runtimes (libclang_rt.fuzzer-x86_64.a, ...) are in
  # libclang-rt-14-dev, not in clang itself
  clang libclang-rt-14-dev
  # core numeric + vision stack
  libeigen3-dev libopencv-dev libceres-dev libopengv-dev libflann-dev libpcl-dev
  # helpers (see README "Dependencies")
  libembree-dev libtbb-dev libcli11-dev nlohmann-json3-dev libfmt-dev
  # SQLite: the features module reads COLMAP databases (eval-features "colmap", interop tests)
  libsqlite3-dev
  # EXIF of users' photos: focal-length priors and camera grouping (io/exif.h)
  libexiv2-dev
  # MPI: the same command on several processes or machines (mpirun -np N mvrecon reconstruct),
  # on the engine clusters already run; optional for the build (MVR_WITH_MPI)
  openmpi-bin libopenmpi-dev
  # METIS: the partitioned mapper's graph partitioner (sparse.partition); optional for the
  # build (MVR_WITH_METIS)
  libmetis-dev
  # tests and benchmarks
  libgtest-dev libgmock-dev libbenchmark-dev
  # the reference we compare against
  colmap
  # the virtual environment of COLMAP 4.2 (pycolmap from PyPI, scripts/setup-colmap42.sh):
  # benchmarks and colmap-labelled tests only
  python3 python3-venv
  # the Python bindings (import mvrecon, tools/python/) and their pytest tests (tests/python/)
  pybind11-dev python3-dev python3-numpy python3-pytest
  # the interactive 3-D view of report.html inlines Debian's three.js when it is installed;
  # chromium renders that report headless in its browser test (both optional for the build)
  libjs-three chromium
)

missing=()
for p in "${PACKAGES[@]}"; do
  if ! dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed"; then
    missing+=("$p")
  fi
done

if [ ${#missing[@]} -eq 0 ]; then
  echo "setup: all ${#PACKAGES[@]} packages already installed"
  exit 0
fi

echo "setup: installing ${#missing[@]} missing packages: ${missing[*]}"
SUDO=""
if [ "$(id -u)" -ne 0 ]; then SUDO="sudo"; fi
export DEBIAN_FRONTEND=noninteractive
$SUDO apt-get update -qq
$SUDO apt-get install -y -qq --no-install-recommends "${missing[@]}"
echo "setup: done"
