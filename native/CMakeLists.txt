# The `hec` command-line tool: main.cpp registers the commands; each native/commands/*.cpp is
# one command (listed below). The pieces live in static libraries so that tests can link them:
# - hec_cli: every command but detect and record (no OpenCV), linked into `hec`;
# - hec_cli_vision: detect and record (OpenCV), linked into `hec-vision`, which `hec detect`
#   and `hec record` run in their place (see main.cpp).
find_package(CLI11 REQUIRED)
# camera_info.cpp reads ROS camera_info and OpenCV FileStorage files with yaml-cpp and pugixml, linked
# from their static archives (Debian's are position-independent) so that `hec` stays a static PIE.
find_library(HEC_YAML_CPP_ARCHIVE NAMES libyaml-cpp.a REQUIRED)
find_library(HEC_PUGIXML_ARCHIVE NAMES libpugixml.a REQUIRED)
set(hec_cli_commands
    commands/algebra_demo.cpp
    commands/calibrate.cpp
    commands/check.cpp
    commands/evaluate.cpp
    commands/experiment.cpp
    commands/fix.cpp
    commands/hw_sim_robot.cpp
    commands/import.cpp
    commands/next_pose.cpp
    commands/simulate.cpp)
set(hec_vision_command_sources commands/hw_detect.cpp commands/hw_record.cpp)

add_library(hec_cli STATIC support.cpp request_options.cpp importers.cpp camera_info.cpp ${hec_cli_commands})
target_link_libraries(hec_cli PUBLIC hec_core hec_fmt CLI11::CLI11 hec_robot PRIVATE ${HEC_YAML_CPP_ARCHIVE} ${HEC_PUGIXML_ARCHIVE})
target_include_directories(hec_cli PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
hec_warnings(hec_cli)

add_library(hec_cli_vision STATIC ${hec_vision_command_sources})
target_link_libraries(hec_cli_vision PUBLIC hec_cli hec_hw)
hec_warnings(hec_cli_vision)

add_executable(hec main.cpp)
target_link_libraries(hec PRIVATE hec_cli)
hec_warnings(hec)
# Linked statically (not with the sanitizers, which need the dynamic runtime): a process start
# then costs about 1 ms instead of 3-4 ms of loading and relocating libstdc++, libm and libc,
# which is a third of a whole `hec calibrate` run at 25 frames. As a static PIE: a plain static
# link registers its unwind tables at start-up, and the first exception (every error message,
# --help) then sorts all of them, a few milliseconds; a static PIE finds them by binary search.
option(HEC_STATIC_TOOL "Link the hec tool statically" ON)
if(HEC_STATIC_TOOL AND NOT HEC_SANITIZE AND NOT HEC_FUZZ)
  target_link_options(hec PRIVATE -static-pie)
endif()

add_executable(hec-vision main.cpp)
target_link_libraries(hec-vision PRIVATE hec_cli_vision)
target_compile_definitions(hec-vision PRIVATE HEC_VISION_COMMANDS)
hec_warnings(hec-vision)
add_dependencies(hec hec-vision)  # `hec detect` and `hec record` need it next to hec

include(GNUInstallDirs)
install(TARGETS hec hec-vision RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
