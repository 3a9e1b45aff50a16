# A program that uses the installed hec library: find_package(hec), link hec::core, `import hec;`.
#   cmake -S . -B build -G Ninja -DCMAKE_CXX_COMPILER=clang++-19 -DCMAKE_PREFIX_PATH=<hec prefix>
#   cmake --build build && build/calibrate_poses
cmake_minimum_required(VERSION 3.28)
project(calibrate_poses LANGUAGES CXX)
set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)

find_package(hec 0.1 REQUIRED)
add_executable(calibrate_poses main.cpp)
target_link_libraries(calibrate_poses PRIVATE hec::core)
