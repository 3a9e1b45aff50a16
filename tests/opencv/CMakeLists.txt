# Side-by-side with OpenCV's cv::calibrateHandEye (Tsai, Park, Horaud, Andreff, Daniilidis).
find_package(OpenCV REQUIRED COMPONENTS core calib3d)
hec_add_test(test_vs_opencv test_vs_opencv.cpp LIBS ${OpenCV_LIBS})
target_include_directories(test_vs_opencv SYSTEM PRIVATE ${OpenCV_INCLUDE_DIRS})
