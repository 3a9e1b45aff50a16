# Fuzz targets (docs/reliability.md). With -DHEC_FUZZ=ON (the build-fuzz/ folder of `make fuzz`,
# configured with -DCMAKE_CXX_FLAGS=-fsanitize=fuzzer-no-link,address,undefined) they are
# libFuzzer executables fuzz_<name>; without it they are plain programs replay_<name> that run
# the committed seeds and regression inputs (corpus/<name>/) once, registered with ctest.
option(HEC_FUZZ "Build the libFuzzer targets (clang, needs -fsanitize=fuzzer-no-link in CMAKE_CXX_FLAGS)" OFF)

set(hec_fuzz_corpus ${CMAKE_CURRENT_SOURCE_DIR}/corpus)

function(hec_fuzz_target name source)
  cmake_parse_arguments(arg "" "" "LIBS;DEFINES" ${ARGN})
  if(HEC_FUZZ)
    set(exe fuzz_${name})
    add_executable(${exe} ${source})
    target_link_options(${exe} PRIVATE -fsanitize=fuzzer)
  else()
    set(exe replay_${name})
    add_executable(${exe} ${source} replay_main.cpp)
    add_test(NAME replay_${name} COMMAND ${exe} ${hec_fuzz_corpus}/${name})
  endif()
  target_link_libraries(${exe} PRIVATE hec_core ${arg_LIBS})
  target_include_directories(${exe} PRIVATE ${CMAKE_CURRENT_SOURCE_DIR} ${PROJECT_SOURCE_DIR})
  target_compile_definitions(${exe} PRIVATE ${arg_DEFINES})
  hec_warnings(${exe})
endfunction()

hec_fuzz_target(session fuzz_session.cpp)
hec_fuzz_target(visp fuzz_importers.cpp LIBS hec_cli DEFINES HEC_FUZZ_FORMAT=1)
hec_fuzz_target(moveit fuzz_importers.cpp LIBS hec_cli DEFINES HEC_FUZZ_FORMAT=2)
hec_fuzz_target(csv fuzz_importers.cpp LIBS hec_cli DEFINES HEC_FUZZ_FORMAT=3)
hec_fuzz_target(tum fuzz_importers.cpp LIBS hec_cli DEFINES HEC_FUZZ_FORMAT=4)
hec_fuzz_target(aesop fuzz_aesop.cpp LIBS hec_hw)
hec_fuzz_target(calibrate fuzz_calibrate.cpp)
