# hec_warnings(target): the project's warning set, as errors when HEC_WERROR is on.
# Third-party headers are included as system headers (global module fragments), so they stay quiet.
function(hec_warnings target)
  target_compile_options(${target} PRIVATE -Wall -Wextra -Wpedantic -Wshadow -Wconversion
                         -Wno-sign-conversion -Wnon-virtual-dtor -Wold-style-cast)
  if(HEC_WERROR)
    target_compile_options(${target} PRIVATE -Werror)
  endif()
endfunction()
