# rarbot._core: the private pybind11 extension, re-exported by python/rarbot/__init__.py.
# bindings/<component>.cc binds cpp/src/<component>; it is compiled when that component exists.
# numpy in and out only: no torch tensors cross this boundary (so no torch_python).
find_package(Python 3.10 REQUIRED COMPONENTS Interpreter Development.Module)
if(NOT pybind11_DIR)
  execute_process(COMMAND "${Python_EXECUTABLE}" -m pybind11 --cmakedir
                  OUTPUT_VARIABLE pybind11_DIR OUTPUT_STRIP_TRAILING_WHITESPACE)
endif()
find_package(pybind11 CONFIG REQUIRED)

set(_sources module.cc)
set(_libs "")
foreach(component ${RARBOT_COMPONENTS})
  if(EXISTS "${CMAKE_CURRENT_SOURCE_DIR}/${component}.cc")
    list(APPEND _sources ${component}.cc)
  endif()
  list(APPEND _libs rarbot_${component})
endforeach()

# module.cc picks its Bind* calls with __has_include("<component>.cc"), which the compiler's
# dependency scan cannot see appear; naming the bound set on its command line recompiles it
# whenever a binding file is added.
list(JOIN _sources "," _bound_sources)
set_source_files_properties(module.cc PROPERTIES COMPILE_DEFINITIONS "RARBOT_BOUND_SOURCES=${_bound_sources}")
# No link-time optimisation: pybind11 adds it unless this is defined, and on the module (thin
# glue over the static component libraries, which are built without it) it cost about 1.5
# minutes of every link for no measurable gain (docs/benchmarks.md, "Set-up").
set(CMAKE_INTERPROCEDURAL_OPTIMIZATION OFF)
pybind11_add_module(_core MODULE ${_sources})
target_link_libraries(_core PRIVATE ${_libs} rarbot_project_options)
target_include_directories(_core PRIVATE "${CMAKE_CURRENT_SOURCE_DIR}")
# The extension finds libtorch_cpu.so inside the torch wheel at run time. In the build tree
# (make build, the editable install) that is the venv's torch. Installed (pip install . /
# pip wheel .) the module sits in site-packages/rarbot/ beside site-packages/torch/: the torch
# it was built against lived in pip's temporary build environment, gone after the build, so the
# path is relative to the module (measured: an absolute one gave "libtorch_cpu.so: cannot open
# shared object file" in a fresh venv).
set_target_properties(_core PROPERTIES INSTALL_RPATH "\$ORIGIN/../torch/lib" BUILD_RPATH "${RARBOT_TORCH_LIBDIR}")
install(TARGETS _core LIBRARY DESTINATION rarbot COMPONENT python)
