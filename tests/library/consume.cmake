# Run by ctest (see CMakeLists.txt): install, configure and build the example against the
# installed tree, run it. Fails with the step's output on any error.
function(step what)
  execute_process(COMMAND ${ARGN} RESULT_VARIABLE rc OUTPUT_VARIABLE out ERROR_VARIABLE err)
  if(NOT rc EQUAL 0)
    message(FATAL_ERROR "${what} failed (${rc}):\n${out}\n${err}")
  endif()
  set(step_output "${out}" PARENT_SCOPE)
endfunction()

file(REMOVE_RECURSE ${WORK})
step("cmake --install" ${CMAKE_COMMAND} --install ${HEC_BUILD} --prefix ${WORK}/prefix)
foreach(f lib/cmake/hec/hecConfig.cmake lib/cmake/hec/hecTargets.cmake lib/libhec_core.a include/hec/modules/hec.cppm)
  if(NOT EXISTS ${WORK}/prefix/${f})
    message(FATAL_ERROR "cmake --install did not install ${f}")
  endif()
endforeach()
step("configuring examples/calibrate_poses" ${CMAKE_COMMAND} -S ${HEC_SOURCE}/examples/calibrate_poses -B ${WORK}/build
     -G Ninja -DCMAKE_MAKE_PROGRAM=${MAKE_PROGRAM} -DCMAKE_CXX_COMPILER=${CXX} -DCMAKE_BUILD_TYPE=Release
     -DCMAKE_PREFIX_PATH=${WORK}/prefix)
step("building examples/calibrate_poses" ${CMAKE_COMMAND} --build ${WORK}/build)
step("running calibrate_poses" ${WORK}/build/calibrate_poses)
message("${step_output}")
foreach(expected "hand_T_camera:" "rejected frames: 7" "verdict:")
  string(FIND "${step_output}" "${expected}" at)
  if(at EQUAL -1)
    message(FATAL_ERROR "calibrate_poses printed no '${expected}'")
  endif()
endforeach()
