// Declarations of the per-component binding functions, each defined in bindings/<component>.cc.
// Conventions (MuJoCo's): check shapes and dtypes first and raise ValueError with the expected
// value; raise OSError for I/O; release the GIL around long C++ loops.
#pragma once

#include <pybind11/pybind11.h>

namespace rarbot::bindings {

void BindGeometry(pybind11::module_& m);
void BindBuffer(pybind11::module_& m);
void BindRobot(pybind11::module_& m);
void BindRobotGrpc(pybind11::module_& m);
void BindSim(pybind11::module_& m);
void BindModels(pybind11::module_& m);
void BindRuntime(pybind11::module_& m);

}  // namespace rarbot::bindings
