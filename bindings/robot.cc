// Python bindings for the robot interface (cpp/include/rarbot/robot.h): RgbdImage, MoveResult,
// CameraIntrinsics and the abstract Robot, with a trampoline so that a driver written in Python
// (subclassing rarbot._core.Robot) can be driven by C++ code such as the runtime.
//
// Robot uses pybind11's smart_holder with trampoline_self_life_support: a C++ std::shared_ptr
// to a Python driver keeps the Python object (and its overrides) alive. C++ subclasses bound
// elsewhere (e.g. the simulator robot) must also be bound with py::smart_holder.
#include "rarbot/robot.h"

#include <pybind11/numpy.h>
#include <pybind11/pybind11.h>
#include <pybind11/stl.h>
#include <pybind11/stl/filesystem.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>
#include <exception>
#include <memory>
#include <optional>
#include <stdexcept>
#include <string>
#include <thread>

#include "bindings.h"
#include "numpy_checks.h"
#include "rarbot/collection_poses.h"
#include "rarbot/plugin_robot.h"

namespace py = pybind11;

namespace rarbot::bindings {
namespace {

// Every virtual forwards to Python. Like pybind11's PYBIND11_OVERRIDE* macros (used as-is for
// the void methods), Call() acquires the GIL itself, so C++ may call from any thread, with or
// without the GIL; it differs only in turning a wrong return type (a forgotten `return`, a
// tuple for a Pose4) into a TypeError that names the method and the expected type.
class PyRobot : public Robot,
                public EpisodeControl,
                public TeachControl,
                public py::trampoline_self_life_support {
 public:
  void connect() override {
    if (CallIfOverridden<py::object>("connect", "None")) return;
  }
  void disconnect() override {
    if (CallIfOverridden<py::object>("disconnect", "None")) return;
  }
  RobotInfo info() override {
    if (auto r = CallIfOverridden<RobotInfo>("info", "rarbot._core.RobotInfo")) return *r;
    return Robot::info();
  }
  // A Python simulator offers episode control by defining reset_episode and judge_episode.
  EpisodeControl* episode_control() override {
    py::gil_scoped_acquire gil;
    const auto* self = static_cast<const Robot*>(this);
    return py::get_override(self, "reset_episode") && py::get_override(self, "judge_episode")
               ? this
               : nullptr;
  }
  // A Python driver offers teach mode by defining set_teach_mode and read_teach.
  TeachControl* teach_control() override {
    py::gil_scoped_acquire gil;
    const auto* self = static_cast<const Robot*>(this);
    return py::get_override(self, "set_teach_mode") && py::get_override(self, "read_teach")
               ? this
               : nullptr;
  }
  void SetTeachMode(bool on) override {
    CallIfOverridden<py::object>("set_teach_mode", "None", on);
  }
  bool TeachMode() override {
    if (auto r = CallIfOverridden<bool>("teach_mode", "bool")) return *r;
    return false;
  }
  TeachSample ReadTeach() override {
    return Call<TeachSample>("read_teach", "rarbot._core.TeachSample");
  }
  void ResetEpisode(std::uint64_t seed) override {
    CallIfOverridden<py::object>("reset_episode", "None", seed);
  }
  TaskOutcome JudgeEpisode(bool settle, double settle_s) override {
    return Call<TaskOutcome>("judge_episode", "rarbot._core.TaskOutcome", settle, settle_s);
  }
  RgbdImage observe() override {
    RgbdImage image = Call<RgbdImage>("observe", "rarbot._core.RgbdImage");
    CheckObservation(image, "Robot.observe() of the Python driver");  // no GIL needed
    return image;
  }
  Pose4 ee_pose() override { return Call<Pose4>("ee_pose", "rarbot._core.Pose4"); }
  MoveResult move_to(const Pose4& target_world) override {
    return Call<MoveResult>("move_to", "rarbot._core.MoveResult", target_world);
  }
  MoveResult move_by(const Pose4& displacement_ee) override {
    if (auto r =
            CallIfOverridden<MoveResult>("move_by", "rarbot._core.MoveResult", displacement_ee)) {
      return *r;
    }
    return Robot::move_by(displacement_ee);  // GIL released again: it calls back in per method
  }
  MoveResult apply_twist(const Twist& twist_ee, double dt) override {
    return Call<MoveResult>("apply_twist", "rarbot._core.MoveResult", twist_ee, dt);
  }
  void set_gripper(double command) override {
    PYBIND11_OVERRIDE_PURE(void, Robot, set_gripper, command);
  }
  // Optional in Python: a driver that senses its gripper returns a GripperState.
  GripperState gripper_state() override {
    if (auto g = CallIfOverridden<GripperState>("gripper_state", "rarbot._core.GripperState"))
      return *g;
    return Robot::gripper_state();
  }
  // Optional in Python: a driver of a simulator returns its simulated time; otherwise wall time.
  double now() override {
    if (auto t = CallIfOverridden<double>("now", "float (seconds)")) return *t;
    return Robot::now();
  }
  // The safety path must never throw: a Python exception is reported as unraisable.
  void stop() override {
    try {
      StopInPython();
    } catch (py::error_already_set& e) {
      py::gil_scoped_acquire gil;
      e.discard_as_unraisable("rarbot Robot.stop() of the Python driver");
    } catch (const std::exception& e) {
      py::gil_scoped_acquire gil;
      PyErr_SetString(PyExc_RuntimeError, e.what());
      PyErr_WriteUnraisable(nullptr);
    }
  }

 private:
  void StopInPython() { PYBIND11_OVERRIDE_PURE_NAME(void, Robot, "stop", stop); }

  template <typename T, typename... Args>
  std::optional<T> CallIfOverridden(const char* name, const char* type_name, const Args&... args) {
    py::gil_scoped_acquire gil;
    py::function override = py::get_override(static_cast<const Robot*>(this), name);
    if (!override) return std::nullopt;
    py::object result = override(args...);
    // None casts to a null reference, which pybind11 reports with reference_cast_error (not a
    // cast_error, and read by the dispatcher as "wrong arguments"); both mean a wrong type here.
    try {
      return result.cast<T>();
    } catch (const py::cast_error&) {
    } catch (const py::reference_cast_error&) {
    }
    throw py::type_error(std::string("Robot.") + name + "() of the Python driver must return " +
                         type_name + ", got " +
                         std::string(py::str(py::type::handle_of(result).attr("__name__"))));
  }

  template <typename T, typename... Args>
  T Call(const char* name, const char* type_name, const Args&... args) {
    if (auto r = CallIfOverridden<T>(name, type_name, args...)) return *std::move(r);
    pybind11::pybind11_fail(std::string("Tried to call pure virtual function \"Robot::") + name +
                            "\"");
  }
};

// uint8 (H, W, 3) and float (H, W) arrays -> RgbdImage (copies). Shapes and dtypes are
// checked first; depth of any float dtype is converted to float32.
RgbdImage ImageFromNumpy(const py::object& rgb_obj, const py::object& depth_obj) {
  const py::array rgb = AsArray(rgb_obj, "RgbdImage: rgb");
  const py::array depth = AsArray(depth_obj, "RgbdImage: depth");
  if (!HasShape(rgb, {kAnySize, kAnySize, 3})) ThrowShape(rgb, "RgbdImage: rgb", "(H, W, 3)");
  if (rgb.dtype().kind() != 'u' || rgb.dtype().itemsize() != 1) {
    throw py::value_error("RgbdImage: rgb: expected dtype uint8 (0..255), got " +
                          std::string(py::str(rgb.dtype())));
  }
  const std::string expected_depth =
      "(" + std::to_string(rgb.shape(0)) + ", " + std::to_string(rgb.shape(1)) + ") (H, W of rgb)";
  if (!HasShape(depth, {rgb.shape(0), rgb.shape(1)}))
    ThrowShape(depth, "RgbdImage: depth", expected_depth);
  if (depth.dtype().kind() != 'f') {
    throw py::value_error("RgbdImage: depth: expected a float dtype (metres), got " +
                          std::string(py::str(depth.dtype())));
  }
  const auto rgb_c =
      py::array_t<std::uint8_t, py::array::c_style | py::array::forcecast>::ensure(rgb);
  const auto depth_c = py::array_t<float, py::array::c_style | py::array::forcecast>::ensure(depth);
  RgbdImage image(static_cast<int>(rgb.shape(0)), static_cast<int>(rgb.shape(1)));
  std::copy(rgb_c.data(), rgb_c.data() + image.rgb.size(), image.rgb.begin());
  std::copy(depth_c.data(), depth_c.data() + image.depth.size(), image.depth.begin());
  return image;
}

py::array_t<std::uint8_t> RgbToNumpy(const RgbdImage& image) {
  py::array_t<std::uint8_t> out(
      {py::ssize_t{image.height}, py::ssize_t{image.width}, py::ssize_t{3}});
  std::copy(image.rgb.begin(), image.rgb.end(), out.mutable_data());
  return out;
}

py::array_t<float> DepthToNumpy(const RgbdImage& image) {
  py::array_t<float> out({py::ssize_t{image.height}, py::ssize_t{image.width}});
  std::copy(image.depth.begin(), image.depth.end(), out.mutable_data());
  return out;
}

std::string Repr(const MoveResult& r) {
  return r.ok ? std::string("MoveResult(ok=True)")
              : "MoveResult(ok=False, reason=" + std::string(py::repr(py::str(r.reason))) + ")";
}

// What _drive_robot_for_test saw, summed over its steps.
struct DriveSummary {
  int observations = 0;
  int moves_ok = 0;
  long long pixels = 0;
  double depth_sum = 0;
  Pose4 final_pose;
};

// The C++ side of the trampoline tests: what the runtime does, n times, with the GIL released
// (and, with in_thread, from a thread that never held it).
DriveSummary DriveRobot(Robot& robot, int steps) {
  DriveSummary s;
  for (int i = 0; i < steps; ++i) {
    const RgbdImage image = robot.observe();
    ++s.observations;
    s.pixels += static_cast<long long>(image.height) * image.width;
    for (float d : image.depth) s.depth_sum += d;
    if (robot.move_by({0.01, 0.0, 0.0, 0.1}).ok) ++s.moves_ok;
    if (robot.apply_twist({Vec3(0.0, 0.0, 0.0), Vec3(0.0, 0.0, 0.0)}, 0.05).ok) ++s.moves_ok;
    robot.set_gripper(i % 2 ? 1.0 : 0.0);
  }
  robot.stop();
  s.final_pose = robot.ee_pose();
  return s;
}

py::dict DriveRobotWithoutGil(const std::shared_ptr<Robot>& robot, int steps, bool in_thread) {
  if (!robot) throw py::value_error("_drive_robot_for_test: robot: expected a Robot, got None");
  if (steps < 0)
    throw py::value_error("_drive_robot_for_test: n: expected >= 0, got " + std::to_string(steps));
  DriveSummary s;
  std::exception_ptr error;
  {
    py::gil_scoped_release release;
    auto body = [&] {
      try {
        s = DriveRobot(*robot, steps);
      } catch (...) {
        error = std::current_exception();
      }
    };
    if (in_thread) {
      std::thread worker(body);
      worker.join();
    } else {
      body();
    }
  }
  if (error) std::rethrow_exception(error);  // a Python exception comes back as itself
  py::dict out;
  out["observations"] = s.observations;
  out["moves_ok"] = s.moves_ok;
  out["pixels"] = s.pixels;
  out["depth_sum"] = s.depth_sum;
  out["final_pose"] = s.final_pose;
  return out;
}

// Holds a robot only on the C++ side, as the runtime does, to test that a Python driver stays
// alive while C++ owns it.
struct RobotHolderForTest {
  std::shared_ptr<Robot> robot;
};

std::string Repr(const CameraModel& c) {
  auto f = [](double v) { return std::string(py::repr(py::float_(v))); };
  return "CameraModel(height=" + std::to_string(c.height) + ", width=" + std::to_string(c.width) +
         ", fx=" + f(c.fx) + ", fy=" + f(c.fy) + ", cx=" + f(c.cx) + ", cy=" + f(c.cy) +
         ", offset_x_m=" + f(c.offset_x_m) + ", offset_y_m=" + f(c.offset_y_m) + ")";
}

EpisodeControl& ControlOf(Robot& robot) {
  EpisodeControl* control = robot.episode_control();
  if (!control)
    throw py::value_error("this robot (driver '" + robot.info().driver +
                          "') has no episode control: only a simulator resets and judges "
                          "episodes");
  return *control;
}

TeachControl& TeachOf(Robot& robot) {
  TeachControl* control = robot.teach_control();
  if (!control)
    throw py::value_error("this robot (driver '" + robot.info().driver +
                          "') has no teach mode (capability 'teach_mode' missing): teach on a "
                          "driver that lets a person guide the arm");
  return *control;
}

std::optional<std::array<double, 3>> ToTuple(const std::optional<Vec3>& v) {
  if (!v) return std::nullopt;
  return std::array<double, 3>{v->x(), v->y(), v->z()};
}

std::optional<Vec3> FromTuple(const std::optional<std::array<double, 3>>& v) {
  if (!v) return std::nullopt;
  return Vec3((*v)[0], (*v)[1], (*v)[2]);
}

void BindRobotInfo(py::module_& m) {
  py::class_<CameraModel>(m, "CameraModel",
                          "Pinhole model of the wrist camera at the delivered image size (pixels) "
                          "and its optical centre in the end-effector yaw frame (metres).")
      .def(py::init<>())
      .def(py::init([](int height, int width, double fx, double fy, double cx, double cy,
                       double offset_x_m, double offset_y_m) {
             CameraModel c{height, width, fx, fy, cx, cy, offset_x_m, offset_y_m};
             try {
               ValidateCameraModel(c, "CameraModel");
             } catch (const std::invalid_argument& e) {
               throw py::value_error(e.what());
             }
             return c;
           }),
           py::arg("height"), py::arg("width"), py::arg("fx"), py::arg("fy"), py::arg("cx"),
           py::arg("cy"), py::arg("offset_x_m") = 0.0, py::arg("offset_y_m") = 0.0)
      .def_static("from_fovy", &CameraModel::FromFovy, py::arg("height"), py::arg("width"),
                  py::arg("fovy_deg"), py::arg("offset_x_m") = 0.0, py::arg("offset_y_m") = 0.0)
      .def_readwrite("height", &CameraModel::height)
      .def_readwrite("width", &CameraModel::width)
      .def_readwrite("fx", &CameraModel::fx)
      .def_readwrite("fy", &CameraModel::fy)
      .def_readwrite("cx", &CameraModel::cx)
      .def_readwrite("cy", &CameraModel::cy)
      .def_readwrite("offset_x_m", &CameraModel::offset_x_m)
      .def_readwrite("offset_y_m", &CameraModel::offset_y_m)
      .def_property_readonly("fovy_deg", &CameraModel::FovyDeg)
      .def("__eq__",
           [](const CameraModel& a, const CameraModel& b) {
             return a.height == b.height && a.width == b.width && a.fx == b.fx && a.fy == b.fy &&
                    a.cx == b.cx && a.cy == b.cy && a.offset_x_m == b.offset_x_m &&
                    a.offset_y_m == b.offset_y_m;
           })
      .def("__repr__", [](const CameraModel& c) { return Repr(c); });

  py::class_<RobotInfo>(m, "RobotInfo", "A driver's self-description (what it observes, accepts).")
      .def(py::init<>())
      .def_readwrite("driver", &RobotInfo::driver)
      .def_readwrite("image_height", &RobotInfo::image_height)
      .def_readwrite("image_width", &RobotInfo::image_width)
      .def_readwrite("camera", &RobotInfo::camera, "CameraModel, or None when unknown")
      .def_readwrite("depth_unit_m", &RobotInfo::depth_unit_m)
      .def_property(
          "workspace_min", [](const RobotInfo& i) { return ToTuple(i.workspace_min); },
          [](RobotInfo& i, const std::optional<std::array<double, 3>>& v) {
            i.workspace_min = FromTuple(v);
          },
          "(x, y, z) metres, or None")
      .def_property(
          "workspace_max", [](const RobotInfo& i) { return ToTuple(i.workspace_max); },
          [](RobotInfo& i, const std::optional<std::array<double, 3>>& v) {
            i.workspace_max = FromTuple(v);
          },
          "(x, y, z) metres, or None")
      .def_readwrite("max_linear_speed", &RobotInfo::max_linear_speed)
      .def_readwrite("max_angular_speed", &RobotInfo::max_angular_speed)
      .def_readwrite("max_linear_accel", &RobotInfo::max_linear_accel)
      .def_readwrite("max_yaw_turn", &RobotInfo::max_yaw_turn,
                     "rad: the largest yaw turn either way from a taught pose the driver "
                     "reaches (0: not stated, any yaw); collection samples within it")
      .def_readwrite("capabilities", &RobotInfo::capabilities)
      .def("has", &RobotInfo::Has, py::arg("capability"))
      .def("__repr__", [](const RobotInfo& i) {
        return "RobotInfo(driver=" + std::string(py::repr(py::str(i.driver))) +
               ", image=" + std::to_string(i.image_height) + "x" + std::to_string(i.image_width) +
               ", camera=" + (i.camera ? Repr(*i.camera) : std::string("None")) + ")";
      });

  // In collection_poses.h (geometry), bound here, where RobotInfo is: PoseSampler is bound by
  // BindGeometry, which runs first.
  m.def(
      "limit_to_robot",
      [](const PoseSampler& sampler, const RobotInfo& info) {
        try {
          return LimitToRobot(sampler, info);
        } catch (const std::invalid_argument& e) {
          throw py::value_error(e.what());
        }
      },
      py::arg("sampler"), py::arg("info"),
      "The sampler within the driver's reach: yaws within info.max_yaw_turn of the bottleneck's "
      "when stated (> 0); unchanged when 0.");

  py::class_<TeachSample>(m, "TeachSample",
                          "One reading of an arm in teach mode: pose (4x4 T_WE, world), gripper "
                          "command, robot time, confirm button.")
      .def(py::init([](const py::object& pose, double gripper, double robot_time_s, bool button) {
             TeachSample t;
             t.pose_world = Se3FromNumpy(pose, "TeachSample: pose");
             if (!std::isfinite(gripper) || gripper < 0 || gripper > 1)
               throw py::value_error("TeachSample: gripper: expected a command in [0, 1], got " +
                                     std::to_string(gripper));
             if (!std::isfinite(robot_time_s))
               throw py::value_error("TeachSample: robot_time_s: expected a finite time");
             t.gripper = gripper;
             t.robot_time_s = robot_time_s;
             t.button = button;
             return t;
           }),
           py::arg("pose"), py::arg("gripper") = 0.0, py::arg("robot_time_s") = 0.0,
           py::arg("button") = false)
      .def_property_readonly("pose", [](const TeachSample& t) { return Se3ToNumpy(t.pose_world); })
      .def_readonly("gripper", &TeachSample::gripper)
      .def_readonly("robot_time_s", &TeachSample::robot_time_s)
      .def_readonly("button", &TeachSample::button)
      .def("__repr__", [](const TeachSample& t) {
        const Vec3 p = t.pose_world.translation();
        return "TeachSample(position=(" + std::to_string(p.x()) + ", " + std::to_string(p.y()) +
               ", " + std::to_string(p.z()) + "), gripper=" + std::to_string(t.gripper) +
               ", robot_time_s=" + std::to_string(t.robot_time_s) +
               ", button=" + (t.button ? "True" : "False") + ")";
      });

  py::class_<TaskOutcome>(m, "TaskOutcome", "A simulated task's verdict.")
      .def(py::init([](bool success, double progress, std::string detail, std::string object,
                       std::string split, std::string task) {
             return TaskOutcome{success,           progress,         std::move(detail),
                                std::move(object), std::move(split), std::move(task)};
           }),
           py::arg("success") = false, py::arg("progress") = 0.0, py::arg("detail") = "",
           py::arg("object") = "", py::arg("split") = "", py::arg("task") = "")
      .def_readwrite("success", &TaskOutcome::success)
      .def_readwrite("progress", &TaskOutcome::progress)
      .def_readwrite("detail", &TaskOutcome::detail)
      .def_readwrite("object", &TaskOutcome::object)
      .def_readwrite("split", &TaskOutcome::split)
      .def_readwrite("task", &TaskOutcome::task)
      .def("__repr__", [](const TaskOutcome& t) {
        return std::string("TaskOutcome(success=") + (t.success ? "True" : "False") +
               ", object=" + std::string(py::repr(py::str(t.object))) +
               ", detail=" + std::string(py::repr(py::str(t.detail))) + ")";
      });
}

}  // namespace

void BindRobot(py::module_& m) {
  BindRobotInfo(m);
  py::class_<CameraIntrinsics>(m, "CameraIntrinsics", "Pinhole intrinsics of the wrist camera.")
      .def(py::init([](int height, int width, double fovy_deg) {
             if (height <= 0 || width <= 0) {
               throw py::value_error("CameraIntrinsics: expected height, width > 0, got " +
                                     std::to_string(height) + ", " + std::to_string(width));
             }
             if (!(fovy_deg > 0 && fovy_deg < 180)) {
               throw py::value_error("CameraIntrinsics: fovy_deg: expected in (0, 180), got " +
                                     std::to_string(fovy_deg));
             }
             return CameraIntrinsics{height, width, fovy_deg};
           }),
           py::arg("height") = 128, py::arg("width") = 128, py::arg("fovy_deg") = 42.0)
      .def_readwrite("height", &CameraIntrinsics::height)
      .def_readwrite("width", &CameraIntrinsics::width)
      .def_readwrite("fovy_deg", &CameraIntrinsics::fovy_deg)
      .def("__eq__",
           [](const CameraIntrinsics& a, const CameraIntrinsics& b) {
             return a.height == b.height && a.width == b.width && a.fovy_deg == b.fovy_deg;
           })
      .def("__repr__", [](const CameraIntrinsics& c) {
        return "CameraIntrinsics(height=" + std::to_string(c.height) +
               ", width=" + std::to_string(c.width) +
               ", fovy_deg=" + std::string(py::repr(py::float_(c.fovy_deg))) + ")";
      });

  py::class_<RgbdImage>(
      m, "RgbdImage", "Wrist RGB-D observation: rgb uint8 (H, W, 3), depth float32 metres (H, W).")
      .def(py::init<>())
      .def(py::init(&ImageFromNumpy), py::arg("rgb"), py::arg("depth"))
      .def_readonly("height", &RgbdImage::height)
      .def_readonly("width", &RgbdImage::width)
      .def_property_readonly("rgb", &RgbToNumpy, "A copy, uint8 (H, W, 3).")
      .def_property_readonly("depth", &DepthToNumpy, "A copy, float32 (H, W), metres.")
      .def("empty", &RgbdImage::empty)
      .def("__repr__",
           [](const RgbdImage& i) {
             return "RgbdImage(height=" + std::to_string(i.height) +
                    ", width=" + std::to_string(i.width) + ")";
           })
      .def(py::pickle(
          [](const RgbdImage& i) { return py::make_tuple(RgbToNumpy(i), DepthToNumpy(i)); },
          [](const py::tuple& t) {
            if (t.size() != 2)
              throw py::value_error("RgbdImage.__setstate__: expected (rgb, depth)");
            return ImageFromNumpy(t[0], t[1]);
          }));

  py::class_<GripperState>(m, "GripperState",
                           "What the gripper holds, as the driver senses it. known=False: the "
                           "driver cannot tell (retrieval is then not filtered by it).")
      .def(py::init([](bool known, bool holding, double width_m) {
             if (!(std::isnan(width_m) || (std::isfinite(width_m) && width_m >= 0)))
               throw py::value_error("GripperState: width_m: expected >= 0 metres or NaN, got " +
                                     std::to_string(width_m));
             return GripperState{known, holding, width_m};
           }),
           py::arg("known") = false, py::arg("holding") = false,
           py::arg("width_m") = std::numeric_limits<double>::quiet_NaN())
      .def_readonly("known", &GripperState::known)
      .def_readonly("holding", &GripperState::holding)
      .def_readonly("width_m", &GripperState::width_m, "metres between the fingers, or NaN")
      .def("__repr__", [](const GripperState& g) {
        return "GripperState(known=" + std::string(g.known ? "True" : "False") +
               ", holding=" + std::string(g.holding ? "True" : "False") +
               ", width_m=" + std::string(py::repr(py::float_(g.width_m))) + ")";
      });

  py::class_<MoveResult>(
      m, "MoveResult",
      "Outcome of a motion command; ok=False carries a reason a person can act on.")
      .def(py::init([](bool ok, std::string reason) {
             return MoveResult{ok, std::move(reason)};
           }),
           py::arg("ok") = true, py::arg("reason") = "")
      .def_static("success", &MoveResult::Ok)
      .def_static("failure", &MoveResult::Fail, py::arg("reason"))
      .def_static("timeout", &MoveResult::Timeout, py::arg("reason"),
                  "A call that did not return within its deadline (ends the episode watchdog).")
      .def_readwrite("ok", &MoveResult::ok)
      .def_readwrite("reason", &MoveResult::reason)
      .def_readwrite("timed_out", &MoveResult::timed_out)
      .def_readwrite("executed_pose", &MoveResult::executed_pose,
                     "Pose4 the driver actually commanded after its own clipping, or None")
      .def_readwrite("executed_twist", &MoveResult::executed_twist,
                     "Twist the driver actually commanded after its own clipping, or None")
      .def("__bool__", [](const MoveResult& r) { return r.ok; })
      .def("__eq__", [](const MoveResult& a,
                        const MoveResult& b) { return a.ok == b.ok && a.reason == b.reason; })
      .def("__repr__", [](const MoveResult& r) { return Repr(r); });

  m.def("validate_pose4", &ValidatePose4, py::arg("pose"), py::arg("what"),
        "MoveResult.success() when every field is finite, else a failure naming `what`.");
  m.def("check_observation", &CheckObservation, py::arg("image"), py::arg("source"),
        "Raises ValueError naming `source` unless the image is non-empty, consistent and has "
        "finite depth >= 0.");

  py::class_<Robot, PyRobot, py::smart_holder>(
      m, "Robot",
      "Abstract robot driver. Subclass it in Python (call super().__init__()) and implement "
      "observe, "
      "ee_pose, move_to, apply_twist, set_gripper and stop; move_by defaults to "
      "move_to(apply_displacement(ee_pose(), d)).")
      .def(py::init<>())
      .def("observe", &Robot::observe, py::call_guard<py::gil_scoped_release>(),
           "Wrist RGB-D observation (RgbdImage).")
      .def("ee_pose", &Robot::ee_pose, py::call_guard<py::gil_scoped_release>(),
           "Current 4-DoF end-effector pose in the world frame.")
      .def("move_to", &Robot::move_to, py::arg("target_world"),
           py::call_guard<py::gil_scoped_release>(), "Blocking motion to a world 4-DoF pose.")
      .def("move_by", &Robot::move_by, py::arg("displacement_ee"),
           py::call_guard<py::gil_scoped_release>(),
           "Blocking motion by a 4-DoF displacement in the end-effector yaw frame.")
      .def("apply_twist", &Robot::apply_twist, py::arg("twist_ee"), py::arg("dt"),
           py::call_guard<py::gil_scoped_release>(),
           "Applies an end-effector-frame twist for dt seconds.")
      .def("set_gripper", &Robot::set_gripper, py::arg("command"),
           py::call_guard<py::gil_scoped_release>(), "Gripper command in [0, 1]: 0 open, 1 closed.")
      .def("stop", &Robot::stop, py::call_guard<py::gil_scoped_release>(),
           "Stops all motion now; never raises.")
      .def("gripper_state", &Robot::gripper_state, py::call_guard<py::gil_scoped_release>(),
           "GripperState: what the gripper holds (optional to override; default unknown).")
      .def("now", &Robot::now, py::call_guard<py::gil_scoped_release>(),
           "The robot's clock in seconds (watchdog and time limits): wall time unless a driver "
           "overrides it (a simulator returns simulated time).")
      .def("connect", &Robot::connect, py::call_guard<py::gil_scoped_release>(),
           "Opens the connection to the arm (a no-op for drivers ready when built).")
      .def("disconnect", &Robot::disconnect, py::call_guard<py::gil_scoped_release>())
      .def("info", &Robot::info, py::call_guard<py::gil_scoped_release>(),
           "RobotInfo: what the driver observes and accepts.")
      .def("__enter__",
           [](const std::shared_ptr<Robot>& self) {
             {
               py::gil_scoped_release release;
               self->connect();
             }
             return self;
           })
      .def("__exit__",
           [](Robot& self, const py::object&, const py::object&, const py::object&) {
             py::gil_scoped_release release;
             self.stop();
             self.disconnect();
           })
      .def("has_teach_control",
           [](Robot& r) {
             py::gil_scoped_release release;
             return r.teach_control() != nullptr;
           })
      .def(
          "set_teach_mode",
          [](Robot& r, bool on) {
            TeachControl& c = TeachOf(r);
            py::gil_scoped_release release;
            c.SetTeachMode(on);
          },
          py::arg("on"),
          "Teach mode on: the arm yields to the person's hand and motion commands are refused.")
      .def(
          "read_teach",
          [](Robot& r) {
            TeachControl& c = TeachOf(r);
            py::gil_scoped_release release;
            return c.ReadTeach();
          },
          "Where the hand has put the arm (TeachSample).")
      .def("has_episode_control",
           [](Robot& r) {
             py::gil_scoped_release release;
             return r.episode_control() != nullptr;
           })
      .def(
          "reset_episode",
          [](Robot& r, std::uint64_t seed) {
            EpisodeControl& c = ControlOf(r);
            py::gil_scoped_release release;
            c.ResetEpisode(seed);
          },
          py::arg("seed"), "A simulator's new episode: the scene placed from `seed`.")
      .def(
          "judge_episode",
          [](Robot& r, bool settle, double settle_s) {
            EpisodeControl& c = ControlOf(r);
            py::gil_scoped_release release;
            return c.JudgeEpisode(settle, settle_s);
          },
          py::arg("settle") = true, py::arg("settle_s") = 2.5,
          "A simulator's task verdict (TaskOutcome), after settle_s of physics when settle.");

  m.def(
      "load_robot_plugin",
      [](const std::filesystem::path& library, const std::filesystem::path& config_path) {
        try {
          py::gil_scoped_release release;
          return LoadRobotPluginFromFiles(library, config_path);
        } catch (const std::invalid_argument& e) {
          throw py::value_error(e.what());
        }
      },
      py::arg("library"), py::arg("config_path") = std::filesystem::path(),
      "A C++ driver plugin (RARBOT_DEFINE_ROBOT_PLUGIN) as a Robot; config_path: its JSON "
      "config file (empty: {}).");
  m.def("_drive_robot_for_test", &DriveRobotWithoutGil, py::arg("robot"), py::arg("n"),
        py::arg("in_thread") = true,
        "Test helper: C++ calls observe, move_by, apply_twist, set_gripper n times then stop and "
        "ee_pose, with the GIL released (from a new thread when in_thread).");
  py::class_<RobotHolderForTest>(m, "_RobotHolderForTest")
      .def(py::init(
               [](std::shared_ptr<Robot> robot) { return RobotHolderForTest{std::move(robot)}; }),
           py::arg("robot"))
      .def(
          "drive",
          [](const RobotHolderForTest& h, int n) { return DriveRobotWithoutGil(h.robot, n, true); },
          py::arg("n"));
}

}  // namespace rarbot::bindings
