# The C++ core: one static library per concern, each from cpp/src/<name>/*.cc, with its
# public headers under cpp/include/rarbot/. A component whose directory has no sources yet
# is skipped, so the tree builds while components land one by one.
include(RarbotComponent)

rarbot_component(geometry DEPS Eigen3::Eigen)
find_package(OpenSSL REQUIRED COMPONENTS Crypto)  # sha256 of buffer files (buffer) and model artefacts (models); libssl-dev
rarbot_component(buffer DEPS rarbot_geometry rarbot::hdf5 nlohmann_json::nlohmann_json OpenSSL::Crypto)
rarbot_component(robot DEPS rarbot_geometry)
if(RARBOT_WITH_SIM)
  # libEGL / libOSMesa are dlopened by the renderer (headers only here): linking libEGL makes
  # MuJoCo 2.2.2 load EGL's GL entry points even for an OSMesa context (see renderer.cc).
  rarbot_component(sim DEPS rarbot_robot rarbot_buffer mujoco::mujoco OpenGL::OpenGL
                        rarbot::opencv ${CMAKE_DL_LIBS})
endif()
rarbot_component(models DEPS rarbot_geometry rarbot::torch nlohmann_json::nlohmann_json OpenSSL::Crypto)
# The runtime's core (index, servo loop, safety, records) needs only geometry; its adapters to the
# TorchScript models and the memory buffer compile when those components exist (RARBOT_HAS_*).
rarbot_component(runtime DEPS $<TARGET_NAME_IF_EXISTS:rarbot_models> $<TARGET_NAME_IF_EXISTS:rarbot_buffer>
                              $<TARGET_NAME_IF_EXISTS:rarbot_robot> $<TARGET_NAME_IF_EXISTS:rarbot_geometry>
                              Eigen3::Eigen nlohmann_json::nlohmann_json Threads::Threads
                              rarbot::opencv)
# Optional approximate retrieval index (Debian libfaiss-dev: a static library needing OpenMP and
# BLAS); without it the runtime has the exact index only and says so when FAISS is asked for.
option(RARBOT_WITH_FAISS "Build the FAISS retrieval index when libfaiss-dev is installed" ON)
if(RARBOT_WITH_FAISS AND TARGET rarbot_runtime)
  find_package(OpenMP QUIET COMPONENTS CXX)
  if(TARGET OpenMP::OpenMP_CXX)
    find_package(faiss CONFIG QUIET)
  endif()
  if(TARGET faiss)
    target_link_libraries(rarbot_runtime PUBLIC faiss)
    target_compile_definitions(rarbot_runtime PUBLIC RARBOT_HAS_faiss=1)
    message(STATUS "rarbot: FAISS found: approximate retrieval index enabled")
  else()
    message(STATUS "rarbot: FAISS not found (apt-get install libfaiss-dev): exact index only")
  endif()
endif()

if(RARBOT_BUILD_APPS)
  add_subdirectory(apps)
endif()
if(RARBOT_BUILD_BENCHMARKS)
  add_subdirectory(bench)
endif()
