# Fuzz targets (docs/reliability.md). Every build has replay_<name>: a plain program that runs the
# committed seeds and regression inputs (corpus/<name>/) once, registered with ctest. With
# -DHEC_SANITIZE=ON -DHEC_FUZZ=ON (build-asan/, `make test-asan` and `make fuzz`) the same objects,
# compiled with -fsanitize=fuzzer-no-link, are also linked with libFuzzer into fuzz_<name>.

set(hec_fuzz_corpus ${CMAKE_CURRENT_SOURCE_DIR}/corpus)

function(hec_fuzz_target name source)
  cmake_parse_arguments(arg "" "" "LIBS;DEFINES" ${ARGN})
  # One object library per target, linked twice: into replay_<name> (always) and, with HEC_FUZZ,
  # into the libFuzzer executable fuzz_<name>.
  add_library(fuzz_input_${name} OBJECT ${source})
  target_link_libraries(fuzz_input_${name} PUBLIC hec_core ${arg_LIBS})
  target_include_directories(fuzz_input_${name} PRIVATE ${CMAKE_CURRENT_SOURCE_DIR} ${PROJECT_SOURCE_DIR})
  target_compile_definitions(fuzz_input_${name} PRIVATE ${arg_DEFINES})
  hec_warnings(fuzz_input_${name})
  add_executable(replay_${name} replay_main.cpp)
  target_link_libraries(replay_${name} PRIVATE fuzz_input_${name})
  hec_warnings(replay_${name})
  add_test(NAME replay_${name} COMMAND replay_${name} ${hec_fuzz_corpus}/${name})
  if(HEC_FUZZ AND HEC_SANITIZE)
    add_executable(fuzz_${name})
    target_link_libraries(fuzz_${name} PRIVATE fuzz_input_${name})
    target_link_options(fuzz_${name} PRIVATE -fsanitize=fuzzer)
  endif()
endfunction()

hec_fuzz_target(session fuzz_session.cpp)
hec_fuzz_target(visp fuzz_importers.cpp LIBS hec_cli DEFINES HEC_FUZZ_FORMAT=1)
hec_fuzz_target(moveit fuzz_importers.cpp LIBS hec_cli DEFINES HEC_FUZZ_FORMAT=2)
hec_fuzz_target(csv fuzz_importers.cpp LIBS hec_cli DEFINES HEC_FUZZ_FORMAT=3)
hec_fuzz_target(tum fuzz_importers.cpp LIBS hec_cli DEFINES HEC_FUZZ_FORMAT=4)
hec_fuzz_target(camera_info fuzz_importers.cpp LIBS hec_cli DEFINES HEC_FUZZ_FORMAT=5)
hec_fuzz_target(target fuzz_importers.cpp LIBS hec_cli DEFINES HEC_FUZZ_FORMAT=6)
hec_fuzz_target(aesop fuzz_aesop.cpp LIBS hec_hw)
hec_fuzz_target(calibrate fuzz_calibrate.cpp)
