#!/usr/bin/env bash
# `pip install --no-build-isolation .` into a fresh virtual environment (reusing the build tree
# BUILD), then the Python tests against what it installed: imported from the environment's
# site-packages, with no PYTHONPATH.
#   tests/python/pip_install.sh BUILD SOURCE HEC_CLI
set -euo pipefail
build="$1" src="$2" cli="$3"
work="$build/pip-install-test"
rm -rf "$work"
mkdir -p "$work"
/usr/bin/python3 -m venv --system-site-packages "$work/venv"   # numpy, pytest, cv2 from Debian
HEC_BUILD_DIR="$build" "$work/venv/bin/python" -m pip install --no-build-isolation --no-index --no-deps -q "$src"
cd "$work"
unset PYTHONPATH
"$work/venv/bin/python" - <<'PY'
import sys, hec
assert hec.__file__.startswith(sys.prefix), f"hec imported from {hec.__file__}, not from the environment {sys.prefix}"
print("pip install: hec from", hec.__file__)
PY
HEC_CLI="$cli" HEC_SOURCE_DIR="$src" "$work/venv/bin/python" -m pytest -q -p no:cacheprovider "$src/tests/python"
