hec_add_test(test_simulate test_simulate.cpp)
