# The `hec` command-line tool: main.cpp registers the commands; every native/commands/*.cpp is
# one command. The pieces live in the static library hec_cli so that tests can link them.
find_package(CLI11 REQUIRED)
file(GLOB hec_cli_commands CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/commands/*.cpp)
add_library(hec_cli STATIC support.cpp importers.cpp ${hec_cli_commands})
target_link_libraries(hec_cli PUBLIC hec_core fmt::fmt CLI11::CLI11 $<TARGET_NAME_IF_EXISTS:hec_hw>)
target_include_directories(hec_cli PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
hec_warnings(hec_cli)

add_executable(hec main.cpp)
target_link_libraries(hec PRIVATE hec_cli)
hec_warnings(hec)
