cmake_minimum_required(VERSION 3.28)
project(hec VERSION 0.1.0 LANGUAGES CXX
        DESCRIPTION "Robust hand-eye calibration with dual quaternions (Schmidt, Vogt & Niemann 2003)")

set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_CXX_SCAN_FOR_MODULES ON)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)
if(NOT CMAKE_BUILD_TYPE)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()
set(CMAKE_RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/bin)

option(HEC_SANITIZE "Build with AddressSanitizer + UndefinedBehaviorSanitizer" OFF)
option(HEC_WERROR "Treat warnings in project code as errors" ON)
option(HEC_FUZZ "With HEC_SANITIZE: coverage instrumentation and the libFuzzer targets (tests/fuzz)" OFF)
option(HEC_NATIVE "Build the native tool, hardware layer and tests (off for the browser build)" ON)

list(APPEND CMAKE_MODULE_PATH ${CMAKE_CURRENT_SOURCE_DIR}/cmake)
include(HecWarnings)

find_package(Eigen3 3.4 REQUIRED NO_MODULE)

if(HEC_SANITIZE)
  add_compile_options(-fsanitize=address,undefined -fno-omit-frame-pointer -fno-sanitize-recover=all)
  add_link_options(-fsanitize=address,undefined)
  if(HEC_FUZZ)  # (sanitizer_common supplies the coverage hooks to programs without libFuzzer)
    add_compile_options(-fsanitize=fuzzer-no-link)
  endif()
endif()

add_subdirectory(modules)

if(HEC_NATIVE)
  enable_testing()
  find_package(fmt REQUIRED)
  # fmt as a static library of our own (cmake/fmt_library.cpp): Debian has no static libfmt, and
  # the `hec` tool is linked statically (its start-up then needs no dynamic loading; see
  # native/CMakeLists.txt). Header-only fmt would compile its formatting core into every file.
  # Its explicit instantiations are fmt 9's (Debian 12); with another fmt, header-only.
  if(fmt_VERSION VERSION_GREATER_EQUAL 9 AND fmt_VERSION VERSION_LESS 10)
    add_library(hec_fmt STATIC cmake/fmt_library.cpp)
    target_include_directories(hec_fmt SYSTEM PUBLIC $<TARGET_PROPERTY:fmt::fmt-header-only,INTERFACE_INCLUDE_DIRECTORIES>)
    target_compile_features(hec_fmt PUBLIC cxx_std_20)
  else()
    add_library(hec_fmt INTERFACE)
    target_link_libraries(hec_fmt INTERFACE fmt::fmt-header-only)
  endif()
  find_package(doctest REQUIRED)
  add_subdirectory(hw)
  add_subdirectory(native)
  add_subdirectory(tests)
  if(NOT HEC_SANITIZE)  # (no test runs the benchmarks; timings under the sanitizers mean nothing)
    add_subdirectory(bench)
  endif()
  if(NOT HEC_SANITIZE)  # (an extension loaded by python3 cannot bring the sanitizer runtime)
    add_subdirectory(python)
  endif()
endif()

if(EMSCRIPTEN)
  add_subdirectory(web)
endif()
