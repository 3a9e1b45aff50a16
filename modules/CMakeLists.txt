# hec_core: the pure mathematics of hec as C++20 named modules (no I/O, no OpenCV), built both
# natively and for the browser.
add_library(hec_core)
target_sources(hec_core PUBLIC FILE_SET CXX_MODULES FILES
  hec.cppm
  algebra/check.cppm
  algebra/quat.cppm
  algebra/pose.cppm
  algebra/dualquat.cppm
)
target_link_libraries(hec_core PUBLIC Eigen3::Eigen)
target_compile_features(hec_core PUBLIC cxx_std_20)
hec_warnings(hec_core)
