# The C++ core: one static library per concern, each from cpp/src/<name>/*.cc, with its
# public headers under cpp/include/rarbot/, defining RARBOT_HAS_<name> for its users. Every
# configuration builds geometry, buffer, robot, models and runtime; sim (RARBOT_WITH_SIM) and
# robot_grpc (RARBOT_WITH_GRPC) are optional, and code that uses them checks RARBOT_HAS_sim /
# RARBOT_HAS_robot_grpc.
include(RarbotComponent)

rarbot_component(geometry DEPS Eigen3::Eigen)
find_package(OpenSSL REQUIRED COMPONENTS Crypto)  # sha256 of buffer files (buffer) and model artefacts (models); libssl-dev
rarbot_component(buffer DEPS rarbot_geometry rarbot::hdf5 nlohmann_json::nlohmann_json OpenSSL::Crypto)
# The plugin loader (plugin_loader.cc) dlopens drivers and checks their JSON config.
rarbot_component(robot DEPS rarbot_geometry nlohmann_json::nlohmann_json ${CMAKE_DL_LIBS})
# The gRPC robot bridge (proto/rarbot/robot/v1/robot.proto): generated C++ in its own library
# (no project warnings on generated code), the client in rarbot_robot_grpc. Debian
# libgrpc++-dev, protobuf-compiler-grpc.
if(RARBOT_WITH_GRPC)
  include(RarbotProto)
  rarbot_component(robot_grpc DEPS rarbot_robot rarbot_robot_proto)
endif()
if(RARBOT_WITH_SIM)
  # libEGL / libOSMesa are dlopened by the renderer (headers only here): linking libEGL makes
  # MuJoCo 2.2.2 load EGL's GL entry points even for an OSMesa context (see renderer.cc).
  rarbot_component(sim DEPS rarbot_robot rarbot_buffer mujoco::mujoco OpenGL::OpenGL
                        rarbot::opencv ${CMAKE_DL_LIBS})
endif()
rarbot_component(models DEPS rarbot_geometry rarbot::torch nlohmann_json::nlohmann_json OpenSSL::Crypto)
# The runtime: its core (index, servo loop, safety, records) and its adapters to the TorchScript
# models and the memory buffer (load.cc, policy_load.cc).
rarbot_component(runtime DEPS rarbot_models rarbot_buffer rarbot_robot rarbot_geometry
                              Eigen3::Eigen nlohmann_json::nlohmann_json Threads::Threads
                              rarbot::opencv)
# Approximate retrieval index (Debian libfaiss-dev, installed by the set-up: a static library
# needing OpenMP and BLAS). Required unless -DRARBOT_WITH_FAISS=OFF, so that a machine without it
# fails at configure time instead of silently building (and testing) the exact index only.
option(RARBOT_WITH_FAISS "Build the FAISS retrieval index (libfaiss-dev)" ON)
if(RARBOT_WITH_FAISS AND TARGET rarbot_runtime)
  find_package(OpenMP REQUIRED COMPONENTS CXX)
  find_package(faiss CONFIG REQUIRED)
  target_link_libraries(rarbot_runtime PUBLIC faiss)
  target_compile_definitions(rarbot_runtime PUBLIC RARBOT_HAS_faiss=1)
endif()

# Robot driver plugins: the simulated arm as the reference plugin (librarbot_sim_robot.so), for
# rarbot-deploy --robot plugin:... and the tests (not part of the Python wheel).
if(TARGET rarbot_sim AND (RARBOT_BUILD_APPS OR RARBOT_BUILD_TESTS)
   AND EXISTS "${CMAKE_CURRENT_SOURCE_DIR}/plugins/CMakeLists.txt")
  add_subdirectory(plugins)
endif()
if(RARBOT_BUILD_APPS)
  add_subdirectory(apps)
endif()
if(RARBOT_BUILD_BENCHMARKS)
  add_subdirectory(bench)
endif()
