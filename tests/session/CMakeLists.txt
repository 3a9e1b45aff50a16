hec_add_test(test_session test_session.cpp)
