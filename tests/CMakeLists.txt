# Unit and end-to-end tests, run by ctest. Each subfolder with a CMakeLists.txt is one area.
# hec_add_test(name sources... [LIBS libs...] [SHARDS n] [TIMEOUT s]) adds a doctest executable
# and registers it; with SHARDS, as n ctest entries name/1 .. name/n that ctest can run side by
# side: entry k runs the k-th test case (in the file's order), the last one every case from the
# n-th on. TIMEOUT applies to every entry.
add_library(hec_test_main OBJECT test_main.cpp)
target_link_libraries(hec_test_main PUBLIC doctest::doctest)

function(hec_add_test name)
  cmake_parse_arguments(arg "" "SHARDS;TIMEOUT" "LIBS" ${ARGN})
  add_executable(${name} ${arg_UNPARSED_ARGUMENTS})
  target_link_libraries(${name} PRIVATE hec_test_main hec_core ${arg_LIBS})
  target_include_directories(${name} PRIVATE ${CMAKE_CURRENT_FUNCTION_LIST_DIR})
  target_compile_definitions(${name} PRIVATE HEC_SOURCE_DIR="${PROJECT_SOURCE_DIR}"
                             HEC_BINARY_DIR="${PROJECT_BINARY_DIR}")
  hec_warnings(${name})
  # Under the sanitizers the many-seed studies (test cases in the doctest suite "study", the
  # accuracy claims) are left out: they repeat paths that the other cases run once, at 60-90x
  # the native time. The native suite runs them all.
  set(filter "")
  if(HEC_SANITIZE)
    set(filter --test-suite-exclude=study)
  endif()
  if(NOT arg_SHARDS)
    add_test(NAME ${name} COMMAND ${name} ${filter})
    set(entries ${name})
  else()
    set(entries "")
    foreach(k RANGE 1 ${arg_SHARDS})
      set(range --first=${k})
      if(k LESS arg_SHARDS)
        list(APPEND range --last=${k})
      endif()
      add_test(NAME ${name}/${k} COMMAND ${name} ${filter} ${range})
      list(APPEND entries ${name}/${k})
    endforeach()
  endif()
  if(arg_TIMEOUT)
    set_tests_properties(${entries} PROPERTIES TIMEOUT ${arg_TIMEOUT})
  endif()
endfunction()

# One folder per area of the product.
foreach(area algebra calib fuzz hw library opencv reliability session sim tool web)
  add_subdirectory(${area})
endforeach()
