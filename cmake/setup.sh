#!/usr/bin/env bash
# Installs what hec needs to build and test, and nothing that is already there.
#   cmake/setup.sh          native build + tests (clang-19, Eigen, fmt, doctest, OpenCV, pybind11, ...)
#   cmake/setup.sh --web    also the browser build and its tests (Emscripten, Chromium)
# Debian packages come from apt (`apt-get update` only when something is missing);
# CMake 4 and Ninja come from npm, pinned by cmake/tools/package-lock.json, into
# cmake/tools/node_modules (git-ignored). A second run changes nothing and takes about a second.
set -euo pipefail
here="$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)"

native_pkgs=(clang-19 lld-19 clang-tools-19 llvm-19 libclang-rt-19-dev
             libeigen3-dev libfmt-dev doctest-dev libopencv-dev libopencv-contrib-dev
             nlohmann-json3-dev libcli11-dev libbenchmark-dev gnuplot-nox
             libyaml-cpp-dev libpugixml-dev   # hec import --camera-info (ROS camera_info, OpenCV FileStorage)
             libc6-dev   # libc.a: the hec tool is linked statically
             python3-dev pybind11-dev python3-numpy python3-pytest python3-opencv  # the Python module
             python3-venv python3-pip python3-setuptools   # pip install . (tested in a venv)
             clang-format-19)  # make format-check (CI)
web_pkgs=(emscripten binaryen chromium libfast-float-dev)  # fast_float: the wasm build's strtod

want=("${native_pkgs[@]}")
[[ "${1:-}" == "--web" ]] && want+=("${web_pkgs[@]}")

missing=()
# node + npm: any install will do (the base image may carry a vendor build of nodejs that
# conflicts with Debian's npm package), so look for the commands, not the packages.
command -v node >/dev/null && command -v npm >/dev/null || missing+=(nodejs npm)
for p in "${want[@]}"; do
  status="$(dpkg-query -W -f='${Status}' "$p" 2>/dev/null || true)"
  [[ "$status" == "install ok installed" ]] || missing+=("$p")
done
if ((${#missing[@]})); then
  echo "setup: installing Debian packages: ${missing[*]}" >&2
  sudo=""; [[ $(id -u) -eq 0 ]] || sudo="sudo"
  export DEBIAN_FRONTEND=noninteractive
  $sudo apt-get update -qq
  $sudo apt-get install -y -qq --no-install-recommends "${missing[@]}" >/dev/null
fi

# npm tools: reinstall only when the lock file changed since the last install.
stamp="$here/tools/node_modules/.hec-lock-stamp"
if ! [[ -f "$stamp" ]] || ! cmp -s "$stamp" "$here/tools/package-lock.json"; then
  echo "setup: installing pinned npm tools (CMake, Ninja, playwright-core)" >&2
  (cd "$here/tools" && npm ci --no-audit --no-fund --loglevel=error >/dev/null)
  cp "$here/tools/package-lock.json" "$stamp"
fi
