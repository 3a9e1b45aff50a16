# Header-only dependencies of the browser build: Eigen 3.4, nlohmann-json and fast_float from the host's
# /usr/include, exposed through a folder in the build tree that holds only symlinks to them (the
# host's /usr/include itself must never be on an Emscripten include path: its libc and libstdc++
# headers are for x86_64). Provides find_package(Eigen3) and find_package(nlohmann_json).
# Included by cmake/emscripten.cmake; with emsdk's toolchain file pass
#   -DCMAKE_PROJECT_TOP_LEVEL_INCLUDES=<source>/cmake/emscripten-deps.cmake
# Override the header locations with HEC_EIGEN_INCLUDE / HEC_NLOHMANN_INCLUDE / HEC_FAST_FLOAT_INCLUDE.
set(HEC_EIGEN_INCLUDE "/usr/include/eigen3" CACHE PATH "folder holding Eigen/ (Eigen 3.4)")
set(HEC_NLOHMANN_INCLUDE "/usr/include" CACHE PATH "folder holding nlohmann/json.hpp")
set(HEC_FAST_FLOAT_INCLUDE "/usr/include" CACHE PATH "folder holding fast_float/fast_float.h")
set(hec_deps "${CMAKE_BINARY_DIR}/wasm-deps")
file(MAKE_DIRECTORY "${hec_deps}/include" "${hec_deps}/Eigen3" "${hec_deps}/nlohmann_json")
foreach(link IN ITEMS "Eigen|${HEC_EIGEN_INCLUDE}/Eigen" "unsupported|${HEC_EIGEN_INCLUDE}/unsupported"
                      "nlohmann|${HEC_NLOHMANN_INCLUDE}/nlohmann" "fast_float|${HEC_FAST_FLOAT_INCLUDE}/fast_float")
  string(REPLACE "|" ";" link "${link}")
  list(GET link 0 name)
  list(GET link 1 target)
  if(NOT EXISTS "${target}")
    message(FATAL_ERROR "emscripten-deps: ${target} not found (install libeigen3-dev nlohmann-json3-dev libfast-float-dev)")
  endif()
  file(CREATE_LINK "${target}" "${hec_deps}/include/${name}" SYMBOLIC)
endforeach()
file(WRITE "${hec_deps}/Eigen3/Eigen3Config.cmake"
"if(NOT TARGET Eigen3::Eigen)
  add_library(Eigen3::Eigen INTERFACE IMPORTED)
  set_target_properties(Eigen3::Eigen PROPERTIES INTERFACE_INCLUDE_DIRECTORIES \"${hec_deps}/include\")
endif()
set(EIGEN3_FOUND TRUE)
")
file(WRITE "${hec_deps}/Eigen3/Eigen3ConfigVersion.cmake" "
file(STRINGS \"${HEC_EIGEN_INCLUDE}/Eigen/src/Core/util/Macros.h\" v REGEX \"define EIGEN_(WORLD|MAJOR|MINOR)_VERSION\")
string(REGEX REPLACE \".*WORLD_VERSION ([0-9]+).*MAJOR_VERSION ([0-9]+).*MINOR_VERSION ([0-9]+).*\" \"\\\\1.\\\\2.\\\\3\" PACKAGE_VERSION \"\${v}\")
if(PACKAGE_FIND_VERSION VERSION_GREATER PACKAGE_VERSION)
  set(PACKAGE_VERSION_COMPATIBLE FALSE)
else()
  set(PACKAGE_VERSION_COMPATIBLE TRUE)
endif()
")
file(WRITE "${hec_deps}/nlohmann_json/nlohmann_jsonConfig.cmake"
"if(NOT TARGET nlohmann_json::nlohmann_json)
  add_library(nlohmann_json::nlohmann_json INTERFACE IMPORTED)
  set_target_properties(nlohmann_json::nlohmann_json PROPERTIES INTERFACE_INCLUDE_DIRECTORIES \"${hec_deps}/include\")
endif()
")
file(WRITE "${hec_deps}/nlohmann_json/nlohmann_jsonConfigVersion.cmake"
"set(PACKAGE_VERSION 3)
set(PACKAGE_VERSION_COMPATIBLE TRUE)
")
set(Eigen3_DIR "${hec_deps}/Eigen3" CACHE PATH "" FORCE)
set(nlohmann_json_DIR "${hec_deps}/nlohmann_json" CACHE PATH "" FORCE)
