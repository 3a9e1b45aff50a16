# The browser viewer: hec_core compiled to WebAssembly with embind bindings, plus the static
# page. Built only by an Emscripten configuration (cmake/emscripten.cmake or emsdk's toolchain
# file, with -DHEC_NATIVE=OFF). The site is assembled in <build>/site.
set(HEC_SITE_DIR ${CMAKE_BINARY_DIR}/site)

# C++ exceptions carry the one-line error messages of bad sessions back to the page; Emscripten
# disables catching by default, so enable it for the library and the bindings alike. WebAssembly's
# own exception handling (Chrome 95, Firefox 100, Safari 15.2 and node 17 on): a call that may
# throw costs nothing until it throws, where -fexceptions routes each one through a JavaScript
# invoke_* trampoline (wasm / native 1.57 -> 1.32 at 100 frames, tests/web/bench.mjs).
target_compile_options(hec_core PUBLIC -fwasm-exceptions)
# 128-bit SIMD (every current browser and node runs it): the vectorised loops of the native build,
# the axis ratings of pair selection above all, vectorise here too.
target_compile_options(hec_core PUBLIC -msimd128)

add_executable(hec_wasm bindings.cpp fast_strtod.cpp)
target_link_libraries(hec_wasm PRIVATE hec_core)
hec_warnings(hec_wasm)
target_link_options(hec_wasm PRIVATE -fwasm-exceptions -lembind -sMODULARIZE=1 -sEXPORT_NAME=create_hec
                    -sENVIRONMENT=web,worker,node -sALLOW_MEMORY_GROWTH=1 -sINITIAL_MEMORY=33554432
                    -Wl,--wrap=strtod)  # fast_strtod.cpp
set_target_properties(hec_wasm PROPERTIES OUTPUT_NAME hec RUNTIME_OUTPUT_DIRECTORY ${HEC_SITE_DIR})

# Front-end libraries from npm (pinned by package-lock.json), copied into the site: no CDN.
set(HEC_WEB_NODE_MODULES ${CMAKE_CURRENT_SOURCE_DIR}/node_modules)
set(hec_vendor
  ${HEC_WEB_NODE_MODULES}/three/build/three.module.min.js
  ${HEC_WEB_NODE_MODULES}/three/examples/jsm/controls/OrbitControls.js
  ${HEC_WEB_NODE_MODULES}/uplot/dist/uPlot.esm.js
  ${HEC_WEB_NODE_MODULES}/uplot/dist/uPlot.min.css)
foreach(f IN LISTS hec_vendor)
  if(NOT EXISTS ${f})
    message(FATAL_ERROR "web: ${f} missing; run `npm ci` in ${CMAKE_CURRENT_SOURCE_DIR}")
  endif()
endforeach()

# Bundled examples: a real data set converted to a session, and simulated sessions.
file(GLOB hec_site_sources CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/site/*)
file(GLOB hec_examples CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/examples/*.json)
set(hec_site_outputs)
foreach(f IN LISTS hec_site_sources)
  get_filename_component(n ${f} NAME)
  list(APPEND hec_site_outputs ${HEC_SITE_DIR}/${n})
  add_custom_command(OUTPUT ${HEC_SITE_DIR}/${n} COMMAND ${CMAKE_COMMAND} -E copy ${f} ${HEC_SITE_DIR}/${n}
                     DEPENDS ${f} VERBATIM)
endforeach()
foreach(f IN LISTS hec_vendor)
  get_filename_component(n ${f} NAME)
  list(APPEND hec_site_outputs ${HEC_SITE_DIR}/vendor/${n})
  add_custom_command(OUTPUT ${HEC_SITE_DIR}/vendor/${n}
                     COMMAND ${CMAKE_COMMAND} -E copy ${f} ${HEC_SITE_DIR}/vendor/${n} DEPENDS ${f} VERBATIM)
endforeach()
foreach(f IN LISTS hec_examples)
  get_filename_component(n ${f} NAME)
  list(APPEND hec_site_outputs ${HEC_SITE_DIR}/examples/${n})
  add_custom_command(OUTPUT ${HEC_SITE_DIR}/examples/${n}
                     COMMAND ${CMAKE_COMMAND} -E copy ${f} ${HEC_SITE_DIR}/examples/${n} DEPENDS ${f} VERBATIM)
endforeach()
add_custom_target(hec_site ALL DEPENDS ${hec_site_outputs} hec_wasm)

# Tests of the wasm API and of the page (node + headless Chromium).
enable_testing()
add_subdirectory(${PROJECT_SOURCE_DIR}/tests/web ${CMAKE_BINARY_DIR}/tests-web)
