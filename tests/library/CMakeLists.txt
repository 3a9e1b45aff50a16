# The library as another project uses it: `cmake --install` into a temporary prefix, then
# examples/calibrate_poses configured against it (find_package(hec), hec::core, import hec),
# built with the same compiler and run. Not in sanitizer builds: the consumer is built without
# the sanitizer runtime the installed archive needs.
if(NOT HEC_SANITIZE)
  add_test(NAME library_install_and_consume
           COMMAND ${CMAKE_COMMAND} -DHEC_BUILD=${PROJECT_BINARY_DIR} -DHEC_SOURCE=${PROJECT_SOURCE_DIR}
                   -DWORK=${CMAKE_CURRENT_BINARY_DIR}/consume -DCXX=${CMAKE_CXX_COMPILER}
                   -DMAKE_PROGRAM=${CMAKE_MAKE_PROGRAM} -P ${CMAKE_CURRENT_SOURCE_DIR}/consume.cmake)
  # Beside the other tests, the recorder's too: a loaded machine costs them time, not accuracy
  # (docs/reliability.md).
  set_tests_properties(library_install_and_consume PROPERTIES TIMEOUT 900)
endif()
