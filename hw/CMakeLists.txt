# hec_hw: the robot side (serial link, AESOP protocol codec, kinematics, capture, pattern
# detection, recorder). Ordinary C++20 with headers; OpenCV stays in here, out of the modules.
find_package(OpenCV REQUIRED COMPONENTS core imgproc imgcodecs calib3d videoio)
find_package(nlohmann_json 3 REQUIRED)
file(GLOB_RECURSE hec_hw_sources CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)
add_library(hec_hw STATIC ${hec_hw_sources})
target_include_directories(hec_hw PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(hec_hw PUBLIC hec_core Eigen3::Eigen fmt::fmt nlohmann_json::nlohmann_json ${OpenCV_LIBS})
target_include_directories(hec_hw SYSTEM PUBLIC ${OpenCV_INCLUDE_DIRS})
target_compile_definitions(hec_hw PRIVATE HEC_HW_DEFAULT_DH="${CMAKE_CURRENT_SOURCE_DIR}/config/aesop3000_dh.json")
hec_warnings(hec_hw)
