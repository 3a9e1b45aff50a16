# The `hec` command-line tool.
find_package(CLI11 REQUIRED)
add_executable(hec main.cpp)
target_link_libraries(hec PRIVATE hec_core fmt::fmt CLI11::CLI11)
hec_warnings(hec)
