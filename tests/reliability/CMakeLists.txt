# Reliability (docs/reliability.md): the bad-input suite of numeric extremes and degenerate motions
# through the `hec` tool, and fault injection on the serial line against `hec record`.
hec_add_test(test_bad_input test_bad_input.cpp LIBS hec_fmt)
add_dependencies(test_bad_input hec)
hec_add_test(test_serial_faults test_serial_faults.cpp LIBS hec_hw)
add_dependencies(test_serial_faults hec)
set_tests_properties(test_serial_faults PROPERTIES TIMEOUT 1800)
