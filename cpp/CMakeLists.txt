# The C++ core: one static library per concern, each from cpp/src/<name>/*.cc, with its
# public headers under cpp/include/rarbot/. A component whose directory has no sources yet
# is skipped, so the tree builds while components land one by one.
include(RarbotComponent)

rarbot_component(geometry DEPS Eigen3::Eigen)
rarbot_component(buffer DEPS rarbot_geometry rarbot::hdf5 nlohmann_json::nlohmann_json)
rarbot_component(robot DEPS rarbot_geometry)
if(RARBOT_WITH_SIM)
  rarbot_component(sim DEPS rarbot_robot rarbot_buffer mujoco::mujoco OpenGL::EGL OpenGL::OpenGL
                        PkgConfig::OSMESA rarbot::opencv ${CMAKE_DL_LIBS})
endif()
rarbot_component(models DEPS rarbot_geometry rarbot::torch nlohmann_json::nlohmann_json)
rarbot_component(runtime DEPS rarbot_models rarbot_buffer rarbot_robot Threads::Threads)

if(RARBOT_BUILD_APPS)
  add_subdirectory(apps)
endif()
if(RARBOT_BUILD_BENCHMARKS)
  add_subdirectory(bench)
endif()
