// The rarbot._core extension module: one Bind* call per component that was built.
#include <pybind11/pybind11.h>

#include "bindings.h"

PYBIND11_MODULE(_core, m) {
  m.doc() = "rarbot C++ core: geometry, memory buffer, robot interface, simulator, runtime";
  m.attr("__version__") = "0.1.0";
#if defined(RARBOT_HAS_geometry) && __has_include("geometry.cc")
  rarbot::bindings::BindGeometry(m);
#endif
#if defined(RARBOT_HAS_buffer) && __has_include("buffer.cc")
  rarbot::bindings::BindBuffer(m);
#endif
#if defined(RARBOT_HAS_robot) && __has_include("robot.cc")
  rarbot::bindings::BindRobot(m);
#endif
#if defined(RARBOT_HAS_robot_grpc) && __has_include("robot_grpc.cc")
  rarbot::bindings::BindRobotGrpc(m);
#endif
#if defined(RARBOT_HAS_sim) && __has_include("sim.cc")
  rarbot::bindings::BindSim(m);
#endif
#if defined(RARBOT_HAS_models) && __has_include("models.cc")
  rarbot::bindings::BindModels(m);
#endif
#if defined(RARBOT_HAS_runtime) && __has_include("runtime.cc")
  rarbot::bindings::BindRuntime(m);
#endif
}
