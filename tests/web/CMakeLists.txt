# Tests of the browser build, registered by the Emscripten configuration only (web/CMakeLists.txt
# adds this folder); `make test-web` runs them. They compare with the native CLI (HEC_NATIVE_CLI).
if(NOT EMSCRIPTEN)
  return()
endif()
set(HEC_NATIVE_CLI ${PROJECT_SOURCE_DIR}/build/bin/hec CACHE FILEPATH "native hec tool the web tests compare with")
find_program(HEC_NODE node REQUIRED)
set(hec_web_env HEC_SITE=${HEC_SITE_DIR} HEC_CLI=${HEC_NATIVE_CLI})
add_test(NAME web_wasm_api COMMAND ${HEC_NODE} --no-experimental-fetch --test ${CMAKE_CURRENT_SOURCE_DIR}/wasm_api.test.mjs)
add_test(NAME web_page COMMAND ${HEC_NODE} --test ${CMAKE_CURRENT_SOURCE_DIR}/page.test.mjs)
set_tests_properties(web_wasm_api web_page PROPERTIES ENVIRONMENT "${hec_web_env}" TIMEOUT 300)
