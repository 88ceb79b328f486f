# rarbot: retrieval, alignment and replay. One CMake project builds the C++ core, the
# pybind11 extension (when driven by scikit-build-core or RARBOT_BUILD_PYTHON=ON), the
# deploy binary, the gtests and the Google Benchmark binaries.
cmake_minimum_required(VERSION 3.24)
project(rarbot VERSION 0.1.0 LANGUAGES C CXX)

set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_POSITION_INDEPENDENT_CODE ON)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)
if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()

option(RARBOT_BUILD_TESTS "Build the gtests" ON)
option(RARBOT_BUILD_BENCHMARKS "Build the Google Benchmark binaries" ON)
option(RARBOT_BUILD_APPS "Build the deploy binary and other apps" ON)
option(RARBOT_BUILD_PYTHON "Build the pybind11 extension rarbot._core" OFF)
if(DEFINED RARBOT_WITH_PYTHON)  # the robot-only build's spelling: -DRARBOT_WITH_PYTHON=OFF
  set(RARBOT_BUILD_PYTHON ${RARBOT_WITH_PYTHON})
endif()
option(RARBOT_WITH_SIM "Build the MuJoCo simulator back-end" ON)
option(RARBOT_WITH_GRPC "Build the gRPC robot bridge (rarbot-deploy --robot grpc://...)" ON)
option(RARBOT_SANITIZE "Build with AddressSanitizer + UBSan" OFF)
if(SKBUILD)
  set(RARBOT_BUILD_PYTHON ON)
  set(RARBOT_BUILD_TESTS OFF)
  set(RARBOT_BUILD_BENCHMARKS OFF)
endif()

find_program(RARBOT_CCACHE ccache)
if(RARBOT_CCACHE AND NOT CMAKE_CXX_COMPILER_LAUNCHER)
  set(CMAKE_CXX_COMPILER_LAUNCHER "${RARBOT_CCACHE}")  # the Python and C++ builds share objects
endif()

list(APPEND CMAKE_MODULE_PATH "${CMAKE_CURRENT_SOURCE_DIR}/cmake")
include(RarbotWarnings)
include(RarbotDependencies)
include(RarbotTorch)

add_subdirectory(cpp)
if(RARBOT_BUILD_PYTHON)
  add_subdirectory(bindings)
endif()
if(RARBOT_BUILD_TESTS)
  enable_testing()
  add_subdirectory(tests/cpp)
endif()
