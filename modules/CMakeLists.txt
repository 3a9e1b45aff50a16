# hec_core (hec::core): the library as C++20 named modules (no I/O, no OpenCV), built natively and
# for the browser. Module interface units (*.cppm) and implementation units (*.cpp) by folder.
add_library(hec_core)
add_library(hec::core ALIAS hec_core)
target_sources(hec_core
  PUBLIC FILE_SET CXX_MODULES BASE_DIRS ${CMAKE_CURRENT_SOURCE_DIR} FILES
    hec.cppm
    algebra/check.cppm
    algebra/random.cppm
    algebra/quat.cppm
    algebra/pose.cppm
    algebra/dualquat.cppm
    algebra/linalg.cppm
    algebra/stats.cppm
    algebra/convention.cppm
    calib/observation.cppm
    calib/diagnose.cppm
    calib/motion.cppm
    calib/select.cppm
    calib/daniilidis.cppm
    calib/ransac.cppm
    calib/model.cppm
    calib/metrics.cppm
    calib/refine.cppm
    calib/image.cppm
    calib/quality.cppm
    calib/calibrate.cppm
    calib/stream.cppm
    calib/guidance.cppm
    calib/remount.cppm
    sim/simulate.cppm
    session/error.cppm
    session/session.cppm
  PRIVATE FILE_SET internal_partitions TYPE CXX_MODULES BASE_DIRS ${CMAKE_CURRENT_SOURCE_DIR} FILES
    session/json_fields.cppm
  PRIVATE
    calib/calibrate.cpp
    calib/diagnose.cpp
    calib/quality.cpp
    calib/stream.cpp
    calib/guidance.cpp
    sim/simulate.cpp
    session/session.cpp
    session/session_read.cpp
    session/session_write.cpp
    session/session_fix.cpp
    session/request.cpp
    session/check.cpp)
# nlohmann-json is used inside hec.session's implementation only (its internal partition
# json_fields, not installed, and the units that import it): not part of the interface.
find_package(nlohmann_json 3 REQUIRED)
target_link_libraries(hec_core PUBLIC Eigen3::Eigen PRIVATE nlohmann_json::nlohmann_json)
target_compile_features(hec_core PUBLIC cxx_std_20)
set_target_properties(hec_core PROPERTIES EXPORT_NAME core)
if(NOT EMSCRIPTEN)
  # Position-independent: the Python extension links it into a shared object. (Not in wasm, where
  # -fPIC changes the target features and the modules' BMIs would no longer match the bindings.)
  set_target_properties(hec_core PROPERTIES POSITION_INDEPENDENT_CODE ON)
endif()
hec_warnings(hec_core)

# `cmake --install`: the library, its module interface units (consumers build their own BMIs with
# the same compiler) and a package configuration: find_package(hec) + hec::core + `import hec;`.
if(NOT EMSCRIPTEN)
  include(GNUInstallDirs)
  include(CMakePackageConfigHelpers)
  set(hec_cmake_dir ${CMAKE_INSTALL_LIBDIR}/cmake/hec)
  install(TARGETS hec_core EXPORT hecTargets
    ARCHIVE DESTINATION ${CMAKE_INSTALL_LIBDIR}
    FILE_SET CXX_MODULES DESTINATION ${CMAKE_INSTALL_INCLUDEDIR}/hec/modules)
  install(EXPORT hecTargets NAMESPACE hec:: DESTINATION ${hec_cmake_dir}
    CXX_MODULES_DIRECTORY cxx-modules)
  configure_package_config_file(${PROJECT_SOURCE_DIR}/cmake/hecConfig.cmake.in
    ${CMAKE_CURRENT_BINARY_DIR}/hecConfig.cmake INSTALL_DESTINATION ${hec_cmake_dir})
  write_basic_package_version_file(${CMAKE_CURRENT_BINARY_DIR}/hecConfigVersion.cmake
    COMPATIBILITY SameMinorVersion)
  install(FILES ${CMAKE_CURRENT_BINARY_DIR}/hecConfig.cmake ${CMAKE_CURRENT_BINARY_DIR}/hecConfigVersion.cmake
    DESTINATION ${hec_cmake_dir})
endif()
