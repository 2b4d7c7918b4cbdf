# Warnings applied to the project's own targets (not to dependencies).
function(saddle_warnings target)
  if(CMAKE_CXX_COMPILER_ID MATCHES "GNU|Clang")
    target_compile_options(${target} PRIVATE -Wall -Wextra -Wshadow -Wconversion -Wsign-conversion
                                             -Wno-sign-conversion)
  endif()
endfunction()
