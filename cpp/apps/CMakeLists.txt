# Binaries. Each app is cpp/apps/<name>.cc and is built only when the components it needs exist.
# rarbot-deploy parses its flags with CLI11 (Debian libcli11-dev, header-only).
find_package(CLI11 CONFIG QUIET)
if(TARGET rarbot_runtime AND TARGET rarbot_sim AND TARGET CLI11::CLI11 AND EXISTS "${CMAKE_CURRENT_SOURCE_DIR}/rarbot_deploy.cc")
  add_executable(rarbot-deploy rarbot_deploy.cc)
  target_link_libraries(rarbot-deploy PRIVATE rarbot_runtime rarbot_sim CLI11::CLI11 rarbot_project_options)
  set_target_properties(rarbot-deploy PROPERTIES BUILD_RPATH "${RARBOT_TORCH_LIBDIR}" INSTALL_RPATH "${RARBOT_TORCH_LIBDIR}")
  install(TARGETS rarbot-deploy RUNTIME DESTINATION bin)
elseif(TARGET rarbot_runtime AND TARGET rarbot_sim)
  message(STATUS "rarbot: CLI11 not found (apt-get install libcli11-dev): rarbot-deploy is not built")
endif()
