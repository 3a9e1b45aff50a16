# hec_core: the library as C++20 named modules (no I/O, no OpenCV), built natively and for the
# browser. Every *.cppm below this folder is a module interface unit; every *.cpp a module
# implementation unit.
file(GLOB_RECURSE hec_module_interfaces CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cppm)
file(GLOB_RECURSE hec_module_implementations CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)
add_library(hec_core)
target_sources(hec_core
  PUBLIC FILE_SET CXX_MODULES FILES ${hec_module_interfaces}
  PRIVATE ${hec_module_implementations})
find_package(nlohmann_json 3 REQUIRED)
target_link_libraries(hec_core PUBLIC Eigen3::Eigen nlohmann_json::nlohmann_json)
target_compile_features(hec_core PUBLIC cxx_std_20)
hec_warnings(hec_core)
