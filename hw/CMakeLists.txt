# The robot side, ordinary C++20 with headers, in two libraries:
# - hec_robot: serial link, AESOP protocol codec, kinematics, robot simulator (no OpenCV);
# - hec_hw: all of hec_robot plus camera, capture and pattern detection (OpenCV stays in here,
#   out of the modules and out of the `hec` executable, see native/main.cpp).
find_package(OpenCV REQUIRED COMPONENTS core imgproc imgcodecs calib3d videoio aruco)
find_package(nlohmann_json 3 REQUIRED)
set(hec_robot_sources
    serial/serial_port.cpp
    protocol/aesop_codec.cpp
    kinematics/dh_model.cpp
    robot/robot_link.cpp
    robot/sim_robot.cpp
    robot/sim_server.cpp)
set(hec_vision_sources
    camera/synthetic_camera.cpp
    capture/frame_source.cpp
    capture/exposure.cpp
    vision/apriltag.cpp
    vision/aprilgrid.cpp
    vision/charuco.cpp
    vision/circles.cpp
    vision/markers.cpp
    vision/chessboard.cpp)

add_library(hec_robot STATIC ${hec_robot_sources})
target_include_directories(hec_robot PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(hec_robot PUBLIC hec_core Eigen3::Eigen hec_fmt nlohmann_json::nlohmann_json)
target_compile_definitions(hec_robot PRIVATE HEC_HW_DEFAULT_DH="${CMAKE_CURRENT_SOURCE_DIR}/config/aesop3000_dh.json")
hec_warnings(hec_robot)

add_library(hec_hw STATIC ${hec_vision_sources})
target_link_libraries(hec_hw PUBLIC hec_robot ${OpenCV_LIBS})
target_include_directories(hec_hw SYSTEM PUBLIC ${OpenCV_INCLUDE_DIRS})
hec_warnings(hec_hw)
