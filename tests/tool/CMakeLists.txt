# End-to-end tests of the `hec` tool: they run build/bin/hec on real and simulated data. One
# program, registered as several ctest tests (doctest filters) so that ctest -j runs them side by side.
find_package(OpenCV REQUIRED COMPONENTS core calib3d)
add_executable(test_tool test_tool.cpp)
target_link_libraries(test_tool PRIVATE hec_test_main hec_core ${OpenCV_LIBS})
target_include_directories(test_tool PRIVATE ${PROJECT_SOURCE_DIR}/tests)
target_include_directories(test_tool SYSTEM PRIVATE ${OpenCV_INCLUDE_DIRS})
target_compile_definitions(test_tool PRIVATE HEC_SOURCE_DIR="${PROJECT_SOURCE_DIR}" HEC_BINARY_DIR="${PROJECT_BINARY_DIR}")
hec_warnings(test_tool)
add_dependencies(test_tool hec)
add_test(NAME test_tool_usage COMMAND test_tool "--test-case=help*,unreadable*")
add_test(NAME test_tool_bad_sessions COMMAND test_tool "--test-case=bad session*")
add_test(NAME test_tool_importers COMMAND test_tool "--test-case=visp*,moveit*,unit*,csv*")
add_test(NAME test_tool_workflow COMMAND test_tool "--test-case=bad importer*,simulate*,experiment*")
add_test(NAME test_tool_guidance COMMAND test_tool "--test-case=verdict*,next-pose*")
add_test(NAME test_tool_streams COMMAND test_tool "--test-case=streams*")
# COST orders the longest tests first (tests/hw/CMakeLists.txt says why).
set_tests_properties(test_tool_streams PROPERTIES COST 60)
