# hec_bench: accuracy and speed of the calibration core side by side with OpenCV's
# cv::calibrateHandEye. Built with everything else (so it cannot rot), run by `make bench`,
# never by ctest (timings are not pass/fail). See docs/benchmarks.md.
find_package(OpenCV REQUIRED COMPONENTS core calib3d)
find_package(CLI11 REQUIRED)

add_executable(hec_bench hec_bench.cpp guidance_study.cpp stream_study.cpp image_study.cpp remount_study.cpp target_study.cpp)
target_link_libraries(hec_bench PRIVATE hec_core hec_fmt CLI11::CLI11 ${OpenCV_LIBS})
target_include_directories(hec_bench SYSTEM PRIVATE ${OpenCV_INCLUDE_DIRS})
target_include_directories(hec_bench PRIVATE ${PROJECT_SOURCE_DIR}/tests)  # support/ethz_asl.hpp: the data sets
target_compile_definitions(hec_bench PRIVATE HEC_SOURCE_DIR="${PROJECT_SOURCE_DIR}"
                           HEC_CLI_PATH="$<TARGET_FILE:hec>")
add_dependencies(hec_bench hec)
hec_warnings(hec_bench)
