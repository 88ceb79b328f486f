// Python bindings for the gRPC robot client (cpp/include/rarbot/robot_grpc/grpc_robot.h): a
// remote arm is a rarbot._core.Robot like any other, so every Python tool drives it through the
// same C++ client as rarbot-deploy (rarbot.robots.connect("grpc://HOST:PORT")).
#include <pybind11/pybind11.h>
#include <pybind11/stl.h>

#include <memory>
#include <stdexcept>
#include <string>

#include "bindings.h"
#include "rarbot/robot_grpc/grpc_robot.h"

namespace py = pybind11;

namespace rarbot::bindings {

void BindRobotGrpc(py::module_& m) {
  py::class_<GrpcRobotOptions>(m, "GrpcRobotOptions", "Deadlines and limits of a GrpcRobot.")
      .def(py::init<>())
      .def_readwrite("connect_timeout_s", &GrpcRobotOptions::connect_timeout_s)
      .def_readwrite("query_deadline_s", &GrpcRobotOptions::query_deadline_s)
      .def_readwrite("observe_deadline_s", &GrpcRobotOptions::observe_deadline_s)
      .def_readwrite("motion_deadline_s", &GrpcRobotOptions::motion_deadline_s)
      .def_readwrite("twist_margin_s", &GrpcRobotOptions::twist_margin_s)
      .def_readwrite("episode_deadline_s", &GrpcRobotOptions::episode_deadline_s)
      .def_readwrite("heartbeat_ms", &GrpcRobotOptions::heartbeat_ms)
      .def_readwrite("max_message_bytes", &GrpcRobotOptions::max_message_bytes);

  py::class_<GrpcRobot, Robot, py::smart_holder>(
      m, "GrpcRobot",
      "A robot served by `rarbot robot serve` (rarbot.robot.v1 over gRPC). Connecting checks "
      "the protocol version; every call has a deadline.")
      .def(py::init([](const std::string& address, const GrpcRobotOptions& options) {
             try {
               ValidateGrpcRobotOptions(options);
             } catch (const std::invalid_argument& e) {
               throw py::value_error(e.what());
             }
             py::gil_scoped_release release;
             return std::make_shared<GrpcRobot>(address, options);
           }),
           py::arg("address"), py::arg("options") = GrpcRobotOptions{})
      .def_property_readonly("address", &GrpcRobot::address)
      .def_property_readonly("connection_error", &GrpcRobot::connection_error,
                             "Non-empty once the server was found unreachable.")
      .def_property_readonly("heartbeats", &GrpcRobot::heartbeats)
      .def(
          "stream_twists",
          [](GrpcRobot& r, const std::vector<Twist>& twists, double dt) {
            int applied = 0;
            MoveResult result;
            {
              py::gil_scoped_release release;
              result = r.StreamTwists(twists, dt, &applied);
            }
            return py::make_tuple(result, applied);
          },
          py::arg("twists"), py::arg("dt"), "Streamed replay: (MoveResult, number applied).");

  m.def(
      "grpc_address_from_url",
      [](const std::string& url) {
        try {
          return GrpcAddressFromUrl(url);
        } catch (const std::invalid_argument& e) {
          throw py::value_error(e.what());
        }
      },
      py::arg("url"), "'grpc://HOST:PORT' -> 'HOST:PORT'.");
}

}  // namespace rarbot::bindings
