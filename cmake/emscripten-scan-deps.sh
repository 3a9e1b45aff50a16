#!/bin/bash
# Module dependency scanner for em++ (CMAKE_CXX_COMPILER_CLANG_SCAN_DEPS). CMake runs
#   <this> -format=p1689 -- /usr/bin/em++ <flags> -x c++ <src> -c -o <obj> ...
# clang-scan-deps would treat "em++" as a host clang driver (x86_64, libstdc++ headers), so the
# compiler is replaced by clang++-19 plus `em++ --cflags` (wasm32 target, sysroot, defines).
set -euo pipefail
export EM_CONFIG="${EM_CONFIG:-$(dirname "$0")/emscripten.config}"
args=()
while [ $# -gt 0 ]; do
  a="$1"; shift
  args+=("$a")
  if [ "$a" = "--" ]; then
    emxx="$1"; shift
    read -r -a emflags <<< "$("$emxx" --cflags)"
    args+=(/usr/lib/llvm-19/bin/clang++ "${emflags[@]}")
  fi
done
exec /usr/lib/llvm-19/bin/clang-scan-deps "${args[@]}"
