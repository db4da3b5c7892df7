# Project-wide compile settings, applied target by target (no global include_directories).
function(toolpose_set_warnings target)
  target_compile_options(${target} PRIVATE -Wall -Wextra -Wpedantic -Wshadow -Wconversion
                                           -Wno-sign-conversion)
  if(TOOLPOSE_WERROR)
    target_compile_options(${target} PRIVATE -Werror)
  endif()
endfunction()
