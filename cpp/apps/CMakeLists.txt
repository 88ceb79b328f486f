# Binaries. Each app is cpp/apps/<name>.cc and is built only when the components it needs exist.
if(TARGET rarbot_runtime AND TARGET rarbot_sim AND EXISTS "${CMAKE_CURRENT_SOURCE_DIR}/rarbot_deploy.cc")
  add_executable(rarbot-deploy rarbot_deploy.cc)
  target_link_libraries(rarbot-deploy PRIVATE rarbot_runtime rarbot_sim rarbot_project_options)
  install(TARGETS rarbot-deploy RUNTIME DESTINATION bin)
endif()
