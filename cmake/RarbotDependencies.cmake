# System dependencies, all from Debian packages installed by scripts/setup_system.sh.
find_package(PkgConfig REQUIRED)
find_package(Eigen3 3.4 REQUIRED NO_MODULE)
find_package(HDF5 REQUIRED COMPONENTS C)
find_package(Threads REQUIRED)
find_package(nlohmann_json 3 REQUIRED)
find_package(OpenCV REQUIRED COMPONENTS core imgproc imgcodecs videoio video)

# HDF5 as one imported target (FindHDF5 gives variables on some CMake versions).
if(NOT TARGET rarbot::hdf5)
  add_library(rarbot::hdf5 INTERFACE IMPORTED)
  target_include_directories(rarbot::hdf5 SYSTEM INTERFACE ${HDF5_INCLUDE_DIRS})
  target_link_libraries(rarbot::hdf5 INTERFACE ${HDF5_C_LIBRARIES})
  target_compile_definitions(rarbot::hdf5 INTERFACE ${HDF5_DEFINITIONS})
endif()

add_library(rarbot::opencv INTERFACE IMPORTED)
target_include_directories(rarbot::opencv SYSTEM INTERFACE ${OpenCV_INCLUDE_DIRS})
target_link_libraries(rarbot::opencv INTERFACE ${OpenCV_LIBS})

if(RARBOT_WITH_SIM)
  # Debian's mujoco config predates CMake 4; the policy minimum is set here, inside the
  # build, never in the user's shell.
  if(NOT DEFINED CMAKE_POLICY_VERSION_MINIMUM)
    set(CMAKE_POLICY_VERSION_MINIMUM 3.5)
  endif()
  find_package(mujoco REQUIRED)
  find_package(OpenGL REQUIRED COMPONENTS OpenGL EGL)
  pkg_check_modules(OSMESA REQUIRED IMPORTED_TARGET osmesa)
endif()

if(RARBOT_BUILD_TESTS)
  find_package(GTest REQUIRED)
endif()
if(RARBOT_BUILD_BENCHMARKS)
  find_package(benchmark REQUIRED)
endif()
