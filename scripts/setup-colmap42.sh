#!/usr/bin/env bash
# Creates the Python virtual environment that holds COLMAP 4.2 (pycolmap 4.2.1 from PyPI) for
# `mvrecon bench --datasets` and the tests labelled colmap, and prints its python's path on stdout.
# Only benchmarks and those tests use it: nothing of mvrecon links against or imports it.
#
# Idempotent: when the venv exists and imports pycolmap 4.2.1 nothing is installed. The only
# download is pip's, from PyPI. Uses Debian's /usr/bin/python3 (python3-venv, see setup.sh), never
# a python found first on PATH.
#
# Usage: scripts/setup-colmap42.sh [--check]   (--check: print the path if ready, else exit 1)
# The venv's folder: $MVR_COLMAP42_VENV, default $HOME/.cache/mvrecon/colmap42-venv.
set -euo pipefail

VERSION=4.2.1
VENV=${MVR_COLMAP42_VENV:-$HOME/.cache/mvrecon/colmap42-venv}
PY="$VENV/bin/python"
BASE_PYTHON=/usr/bin/python3

ready() {
  [ -x "$PY" ] && "$PY" -c "import pycolmap, sys; sys.exit(pycolmap.__version__ != '$VERSION')" \
    >/dev/null 2>&1
}

if ready; then
  echo "$PY"
  exit 0
fi
if [ "${1:-}" = "--check" ]; then
  echo "setup-colmap42: no pycolmap $VERSION in $VENV (run scripts/setup-colmap42.sh)" >&2
  exit 1
fi

if [ ! -x "$BASE_PYTHON" ]; then
  echo "setup-colmap42: $BASE_PYTHON not found (Debian's python3; run scripts/setup.sh)" >&2
  exit 1
fi
if [ ! -x "$PY" ]; then
  echo "setup-colmap42: creating $VENV" >&2
  mkdir -p "$(dirname "$VENV")"
  if ! "$BASE_PYTHON" -m venv "$VENV" >&2; then
    echo "setup-colmap42: '$BASE_PYTHON -m venv' failed (is python3-venv installed? scripts/setup.sh)" >&2
    exit 1
  fi
fi
echo "setup-colmap42: installing pycolmap==$VERSION into $VENV" >&2
"$PY" -m pip install --quiet --disable-pip-version-check "pycolmap==$VERSION" >&2
if ! ready; then
  echo "setup-colmap42: $PY still cannot import pycolmap $VERSION" >&2
  exit 1
fi
echo "$PY"
