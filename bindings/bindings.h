// Declarations of the per-component binding functions, each defined in bindings/<component>.cc.
// Conventions (MuJoCo's): check shapes and dtypes first and raise ValueError with the expected
// value; raise OSError for I/O; release the GIL around long C++ loops.
#pragma once

#include <pybind11/numpy.h>
#include <pybind11/pybind11.h>

#include <string>

#include "rarbot/geometry.h"

namespace rarbot::bindings {

void BindGeometry(pybind11::module_& m);

// SE(3) across the boundary, as every binding does it: a (4, 4) float64 array; the reader
// checks it is a rigid transform and raises ValueError naming `where` (bindings/geometry.cc).
pybind11::array_t<double> Se3ToNumpy(const SE3& T);
SE3 Se3FromNumpy(const pybind11::handle& obj, const std::string& where);
void BindBuffer(pybind11::module_& m);
void BindRobot(pybind11::module_& m);
void BindRobotGrpc(pybind11::module_& m);
void BindSim(pybind11::module_& m);
void BindModels(pybind11::module_& m);
void BindRuntime(pybind11::module_& m);

}  // namespace rarbot::bindings
