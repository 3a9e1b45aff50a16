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
add_test(NAME test_tool_importers COMMAND test_tool "--test-case=visp*,moveit*,unit*,csv*,import*")
add_test(NAME test_tool_workflow COMMAND test_tool "--test-case=bad importer*,simulate*,experiment*,check*")
add_test(NAME test_tool_guidance COMMAND test_tool "--test-case=verdict*,next-pose*")
add_test(NAME test_tool_streams COMMAND test_tool "--test-case=streams*")

# The input doctor end to end on every shipped real set (tests/data), through hec and hec-vision.
add_executable(test_doctor test_doctor.cpp)
target_link_libraries(test_doctor PRIVATE hec_test_main hec_core)
target_include_directories(test_doctor PRIVATE ${PROJECT_SOURCE_DIR}/tests)
target_compile_definitions(test_doctor PRIVATE HEC_SOURCE_DIR="${PROJECT_SOURCE_DIR}" HEC_BINARY_DIR="${PROJECT_BINARY_DIR}")
hec_warnings(test_doctor)
add_dependencies(test_doctor hec hec-vision)
# Under the sanitizers (60-90x slower through the CLI on the long streams) the real sets as they are
# only; the mistakes' code paths run there through test_diagnose and test_doctor_imports.
if(HEC_SANITIZE)
  add_test(NAME test_doctor_real_sets COMMAND test_doctor "--test-case=the shipped*")
else()
  add_test(NAME test_doctor_real_sets COMMAND test_doctor "--test-case=the shipped*,every mistake*")
endif()
add_test(NAME test_doctor_imports COMMAND test_doctor "--test-case=an import*,robot poses exported*,a misread*,hec fix*")
set_tests_properties(test_doctor_real_sets test_doctor_imports PROPERTIES TIMEOUT 900)
