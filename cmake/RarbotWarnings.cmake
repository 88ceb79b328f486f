# Warnings are errors for project code only (never for third-party headers, which are
# included as SYSTEM). Applied per target through rarbot_project_options().
add_library(rarbot_project_options INTERFACE)
target_compile_options(rarbot_project_options INTERFACE -Wall -Wextra -Werror)
if(RARBOT_SANITIZE)
  target_compile_options(rarbot_project_options INTERFACE
    -fsanitize=address,undefined -fno-omit-frame-pointer -fno-sanitize-recover=undefined)
  target_link_options(rarbot_project_options INTERFACE -fsanitize=address,undefined)
endif()
