# Binaries. rarbot-deploy needs the runtime (LibTorch, HDF5, OpenCV) and drives the simulator in
# process when it is built (RARBOT_WITH_SIM), an arm over gRPC when that is built
# (RARBOT_WITH_GRPC) and driver plugins always; the robot-only build (no MuJoCo, no GL, no
# Python) is RARBOT_WITH_SIM=OFF. Flags are parsed with CLI11 (Debian libcli11-dev).
find_package(CLI11 CONFIG REQUIRED)
if(TARGET rarbot_runtime)
  # main() is the sequence of the steps in deploy/: options (the flags), runner (the method
  # loaded and fitted to each robot), episodes (the loop, its tallies, records and videos),
  # results (the summary and the JSON); robots and policies are what --robot and --method name.
  add_executable(rarbot-deploy rarbot_deploy.cc deploy/options.cc deploy/runner.cc
                 deploy/episodes.cc deploy/video.cc deploy/results.cc deploy/robots.cc
                 deploy/policies.cc)
  target_include_directories(rarbot-deploy PRIVATE "${CMAKE_CURRENT_SOURCE_DIR}")
  target_link_libraries(rarbot-deploy PRIVATE rarbot_runtime rarbot_robot CLI11::CLI11
                        $<TARGET_NAME_IF_EXISTS:rarbot_sim> $<TARGET_NAME_IF_EXISTS:rarbot_robot_grpc>
                        rarbot_project_options)
  set_target_properties(rarbot-deploy PROPERTIES BUILD_RPATH "${RARBOT_TORCH_LIBDIR}" INSTALL_RPATH "${RARBOT_TORCH_LIBDIR}")
  install(TARGETS rarbot-deploy RUNTIME DESTINATION bin)
endif()
