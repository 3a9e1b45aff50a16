hec_add_test(test_quat test_quat.cpp)
hec_add_test(test_dualquat test_dualquat.cpp)
hec_add_test(test_linalg test_linalg.cpp)
