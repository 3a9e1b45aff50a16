hec_add_test(test_select test_select.cpp)
hec_add_test(test_daniilidis test_daniilidis.cpp)
hec_add_test(test_calibrate test_calibrate.cpp)
hec_add_test(test_accuracy test_accuracy.cpp)
