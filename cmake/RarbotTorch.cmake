# LibTorch for the C++ runtime, decided BEFORE find_package(Torch) is ever called, because
# Torch's CMake for a CUDA build hard-fails (FATAL_ERROR, uncatchable) without a matching CUDA
# toolkit and GPU arch list. See docs/libtorch.md.
#
# RARBOT_TORCH_MODE:
#   AUTO    (default) PACKAGE when Torch_DIR / LIBTORCH_DIR points at a stand-alone LibTorch, or
#           the torch wheel is a CPU build, or a GPU + nvcc are present; WHEEL otherwise.
#   PACKAGE find_package(Torch) (a robot with a LibTorch distribution or a usable CUDA set-up).
#   WHEEL   link CPU-only against the wheel's torch_cpu + c10, never calling find_package(Torch).
# Either way the result is the target rarbot::torch (CPU: torch_cpu + c10 only).
set(RARBOT_TORCH_MODE "AUTO" CACHE STRING "AUTO, PACKAGE or WHEEL")
set(LIBTORCH_DIR "" CACHE PATH "Root of a stand-alone LibTorch distribution (optional)")

if(NOT Python_EXECUTABLE)
  if(EXISTS "${CMAKE_CURRENT_SOURCE_DIR}/.venv/bin/python")
    set(Python_EXECUTABLE "${CMAKE_CURRENT_SOURCE_DIR}/.venv/bin/python")
  endif()
endif()
find_package(Python 3.10 COMPONENTS Interpreter)

set(_rarbot_torch_root "")
set(_rarbot_torch_cuda "")
set(_rarbot_torch_abi "1")
if(Python_Interpreter_FOUND AND NOT LIBTORCH_DIR)
  execute_process(
    COMMAND "${Python_EXECUTABLE}" -c
      "import os,torch;print(os.path.dirname(torch.__file__));print(torch.version.cuda or '');print(int(torch._C._GLIBCXX_USE_CXX11_ABI))"
    OUTPUT_VARIABLE _rarbot_torch_out RESULT_VARIABLE _rarbot_torch_rc ERROR_QUIET
    OUTPUT_STRIP_TRAILING_WHITESPACE)
  if(_rarbot_torch_rc EQUAL 0)
    string(REPLACE "\n" ";" _rarbot_torch_out "${_rarbot_torch_out}")
    list(GET _rarbot_torch_out 0 _rarbot_torch_root)
    list(LENGTH _rarbot_torch_out _n)
    if(_n GREATER 2)
      list(GET _rarbot_torch_out 1 _rarbot_torch_cuda)
      list(GET _rarbot_torch_out 2 _rarbot_torch_abi)
    elseif(_n GREATER 1)
      list(GET _rarbot_torch_out 1 _rarbot_torch_abi)
    endif()
  endif()
endif()

set(_mode "${RARBOT_TORCH_MODE}")
if(_mode STREQUAL "AUTO")
  set(_gpu_ok OFF)
  find_program(_rarbot_nvidia_smi nvidia-smi)
  find_program(_rarbot_nvcc nvcc PATHS /usr/local/cuda/bin)
  if(_rarbot_nvidia_smi AND _rarbot_nvcc)
    execute_process(COMMAND "${_rarbot_nvidia_smi}" -L RESULT_VARIABLE _smi_rc OUTPUT_QUIET ERROR_QUIET)
    if(_smi_rc EQUAL 0)
      set(_gpu_ok ON)
    endif()
  endif()
  if(LIBTORCH_DIR OR Torch_DIR)
    set(_mode PACKAGE)
  elseif(_rarbot_torch_root AND _rarbot_torch_cuda STREQUAL "")
    set(_mode PACKAGE)  # CPU wheel: its Torch config has no CUDA to trip over
  elseif(_gpu_ok)
    set(_mode PACKAGE)
  else()
    set(_mode WHEEL)
  endif()
endif()

if(_mode STREQUAL "PACKAGE")
  if(LIBTORCH_DIR)
    list(PREPEND CMAKE_PREFIX_PATH "${LIBTORCH_DIR}")
  elseif(_rarbot_torch_root AND NOT Torch_DIR)
    set(Torch_DIR "${_rarbot_torch_root}/share/cmake/Torch")
  endif()
  find_package(Torch REQUIRED)
  add_library(rarbot::torch INTERFACE IMPORTED)
  # torch_cpu + c10 only: CPU inference never needs libtorch_cuda.
  target_link_libraries(rarbot::torch INTERFACE torch_cpu c10)
  target_include_directories(rarbot::torch SYSTEM INTERFACE ${TORCH_INCLUDE_DIRS})
  get_target_property(_torch_lib torch_cpu IMPORTED_LOCATION)
  if(NOT _torch_lib)
    get_target_property(_torch_lib torch_cpu IMPORTED_LOCATION_RELEASE)
  endif()
  get_filename_component(RARBOT_TORCH_LIBDIR "${_torch_lib}" DIRECTORY)
elseif(_mode STREQUAL "WHEEL")
  if(NOT _rarbot_torch_root)
    message(FATAL_ERROR
      "rarbot: RARBOT_TORCH_MODE=WHEEL needs an importable torch; none found with "
      "Python_EXECUTABLE='${Python_EXECUTABLE}'. Run 'make venv', or pass -DLIBTORCH_DIR=/path/to/libtorch.")
  endif()
  set(RARBOT_TORCH_LIBDIR "${_rarbot_torch_root}/lib")
  find_library(RARBOT_TORCH_CPU_LIB torch_cpu PATHS "${RARBOT_TORCH_LIBDIR}" NO_DEFAULT_PATH REQUIRED)
  find_library(RARBOT_C10_LIB c10 PATHS "${RARBOT_TORCH_LIBDIR}" NO_DEFAULT_PATH REQUIRED)
  add_library(rarbot::torch INTERFACE IMPORTED)
  target_link_libraries(rarbot::torch INTERFACE "${RARBOT_TORCH_CPU_LIB}" "${RARBOT_C10_LIB}")
  target_include_directories(rarbot::torch SYSTEM INTERFACE
    "${_rarbot_torch_root}/include" "${_rarbot_torch_root}/include/torch/csrc/api/include")
  target_compile_definitions(rarbot::torch INTERFACE _GLIBCXX_USE_CXX11_ABI=${_rarbot_torch_abi})
else()
  message(FATAL_ERROR "rarbot: RARBOT_TORCH_MODE must be AUTO, PACKAGE or WHEEL, got '${RARBOT_TORCH_MODE}'")
endif()
set(RARBOT_TORCH_MODE_USED "${_mode}" CACHE INTERNAL "")
message(STATUS "rarbot: LibTorch mode ${_mode}, libraries in ${RARBOT_TORCH_LIBDIR}")
# Binaries find libtorch_cpu.so at run time without LD_LIBRARY_PATH.
list(APPEND CMAKE_BUILD_RPATH "${RARBOT_TORCH_LIBDIR}")
list(APPEND CMAKE_INSTALL_RPATH "${RARBOT_TORCH_LIBDIR}")
