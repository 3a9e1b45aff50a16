# Toolchain file for the browser build on Debian 12: Debian's emscripten 3.1.6 driven by Debian's
# LLVM 19 (clang-19, wasm-ld-19) and binaryen. apt: emscripten binaryen llvm-19 lld-19 clang-tools-19.
# Everything Debian-specific lives here; with a current emsdk use its own
# cmake/Modules/Platform/Emscripten.cmake instead (see docs/web.md).
#   cmake -S . -B build-web -G Ninja -DCMAKE_TOOLCHAIN_FILE=cmake/emscripten.cmake -DHEC_NATIVE=OFF
get_filename_component(hec_em_dir "${CMAKE_CURRENT_LIST_FILE}" DIRECTORY)
set(HEC_EM_CONFIG "${hec_em_dir}/emscripten.config")

# Configure-time environment (compiler identification, try_compile).
set(ENV{EM_CONFIG} "${HEC_EM_CONFIG}")
set(ENV{NODE_PATH} "/usr/share/nodejs")  # Debian's node-acorn, needed by emcc's JS optimizer
include(/usr/share/emscripten/cmake/Modules/Platform/Emscripten.cmake)

# Build-time environment for every em++ compile and link.
set(CMAKE_CXX_COMPILER_LAUNCHER /usr/bin/env EM_CONFIG=${HEC_EM_CONFIG} NODE_PATH=/usr/share/nodejs)
set(CMAKE_CXX_LINKER_LAUNCHER /usr/bin/env EM_CONFIG=${HEC_EM_CONFIG} NODE_PATH=/usr/share/nodejs)

# Emscripten 3.1.6 ships no module scanner of its own: scan as clang-19 with em++'s flags.
set(CMAKE_CXX_COMPILER_CLANG_SCAN_DEPS "${hec_em_dir}/emscripten-scan-deps.sh" CACHE FILEPATH "" FORCE)

# Emscripten 3.1.6 output calls fetch() when it exists; node >= 18 has it and fails on file paths.
set(CMAKE_CROSSCOMPILING_EMULATOR "/usr/bin/node;--no-experimental-fetch" CACHE FILEPATH "" FORCE)

# Emscripten 3.1.6's libc++ 13 lacks <source_location>: a small stand-in (see the file).
if(NOT CMAKE_CXX_FLAGS_INIT MATCHES "emscripten-compat")
  string(APPEND CMAKE_CXX_FLAGS_INIT " -isystem ${hec_em_dir}/emscripten-compat")
endif()

# Header-only dependencies (Eigen, nlohmann-json) without /usr/include on the include path.
include("${hec_em_dir}/emscripten-deps.cmake")
