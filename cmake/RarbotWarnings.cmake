# Warnings are errors for project code only (never for third-party headers, which are
# included as SYSTEM). Applied per target through rarbot_project_options().
add_library(rarbot_project_options INTERFACE)
target_compile_options(rarbot_project_options INTERFACE -Wall -Wextra -Werror)
if(RARBOT_SANITIZE)
  target_compile_options(rarbot_project_options INTERFACE
    -fsanitize=address,undefined -fno-omit-frame-pointer -fno-sanitize-recover=undefined
    # GCC 12's flow analysis gives false positives on instrumented libstdc++ code (std::regex,
    # std::string): keep them visible as warnings in this build only.
    -Wno-error=maybe-uninitialized -Wno-error=restrict -Wno-error=stringop-overflow
    -Wno-error=array-bounds -Wno-error=uninitialized)
  target_link_options(rarbot_project_options INTERFACE -fsanitize=address,undefined)
endif()
