// Python bindings for the simulator (cpp/include/rarbot/sim/): ObjectSpec and the catalog
// look-up, World (MuJoCo tabletop), Renderer (EGL / OSMesa), SimRobot (a rarbot._core.Robot)
// and VideoRecorder. Images come back as numpy arrays; long physics loops release the GIL.
//
// BindSimCatalog (below) binds ObjectSpec and Catalog; the types that use them (task predicates,
// the demonstrator, collection) are bound by BindSimContent (sim_catalog_bindings.h) after it.
#include <pybind11/eigen.h>
#include <pybind11/numpy.h>
#include <pybind11/pybind11.h>
#include <pybind11/stl.h>
#include <pybind11/stl/filesystem.h>

#include <algorithm>
#include <cmath>
#include <map>
#include <memory>
#include <string>

#include "bindings.h"
#include "numpy_checks.h"
#include "rarbot/sim/catalog.h"
#include "rarbot/sim/renderer.h"
#include "rarbot/sim/sim_robot.h"
#include "rarbot/sim/video.h"
#include "rarbot/sim/world.h"
#include "sim_catalog_bindings.h"  // BindSimContent

namespace py = pybind11;

namespace rarbot::bindings {
namespace {

using sim::GlBackend;
using sim::ObjectSpec;
using sim::Renderer;
using sim::SimRobot;
using sim::World;
using sim::WorldConfig;

py::array_t<std::uint8_t> Rgb(const RgbdImage& image) {
  py::array_t<std::uint8_t> out(
      {py::ssize_t{image.height}, py::ssize_t{image.width}, py::ssize_t{3}});
  std::copy(image.rgb.begin(), image.rgb.end(), out.mutable_data());
  return out;
}
py::array_t<float> Depth(const RgbdImage& image) {
  py::array_t<float> out({py::ssize_t{image.height}, py::ssize_t{image.width}});
  std::copy(image.depth.begin(), image.depth.end(), out.mutable_data());
  return out;
}
py::tuple RgbDepth(const RgbdImage& image) { return py::make_tuple(Rgb(image), Depth(image)); }

// 4x4 float64 numpy <-> SE3.
py::array_t<double> Matrix(const SE3& T) {
  py::array_t<double> out({4, 4});
  auto m = out.mutable_unchecked<2>();
  for (int r = 0; r < 4; ++r)
    for (int c = 0; c < 4; ++c) m(r, c) = T.matrix()(r, c);
  return out;
}
SE3 FromMatrix(const py::object& obj, const std::string& where) {
  const auto a = Float64WithShape(obj, where, {4, 4}, "(4, 4)");
  auto m = a.unchecked<2>();
  SE3 T = SE3::Identity();
  for (int r = 0; r < 3; ++r)
    for (int c = 0; c < 4; ++c) T.matrix()(r, c) = m(r, c);
  if (!T.matrix().allFinite()) throw py::value_error(where + ": expected finite values");
  const Eigen::Matrix3d R = T.linear();
  if ((R.transpose() * R - Eigen::Matrix3d::Identity()).norm() > 1e-6 || R.determinant() < 0)
    throw py::value_error(where + ": expected a rigid transform (orthonormal rotation, det +1)");
  return T;
}

GlBackend BackendArg(const std::string& name) {
  if (name.empty()) return sim::DefaultGlBackend();
  try {
    return sim::ParseGlBackend(name);
  } catch (const std::invalid_argument& e) {
    throw py::value_error(std::string("backend: ") + e.what());
  }
}

ObjectSpec LookUpObject(const std::string& name, std::uint64_t catalog_seed) {
  return sim::Catalog::Procedural(catalog_seed).Get(name);
}

// ObjectSpec.params as a live mapping: pybind11 would convert the std::map to a fresh dict on
// every access, so `spec.params["lift_height"] = 0.3` changed a copy and was lost.
struct ParamsView {
  ObjectSpec* spec;
};

void BindParamsView(py::module_& m) {
  auto cls =
      py::class_<ParamsView>(m, "ObjectSpecParams",
                             "ObjectSpec.params: a live str -> float mapping of the spec's task "
                             "parameters (assignments change the spec).")
          .def("__getitem__",
               [](const ParamsView& v, const std::string& k) {
                 const auto it = v.spec->params.find(k);
                 if (it == v.spec->params.end()) throw py::key_error(k);
                 return it->second;
               })
          .def("__setitem__",
               [](ParamsView& v, const std::string& k, double x) { v.spec->params[k] = x; })
          .def("__delitem__",
               [](ParamsView& v, const std::string& k) {
                 if (!v.spec->params.erase(k)) throw py::key_error(k);
               })
          .def("__contains__",
               [](const ParamsView& v, const py::object& k) {
                 return py::isinstance<py::str>(k) &&
                        v.spec->params.count(k.cast<std::string>()) > 0;
               })
          .def("__len__", [](const ParamsView& v) { return v.spec->params.size(); })
          .def("__iter__",
               [](const ParamsView& v) {
                 py::list keys;
                 for (const auto& kv : v.spec->params) keys.append(kv.first);
                 return py::iter(keys);
               })
          .def("keys",
               [](const ParamsView& v) {
                 py::list keys;
                 for (const auto& kv : v.spec->params) keys.append(kv.first);
                 return keys;
               })
          .def("values",
               [](const ParamsView& v) {
                 py::list out;
                 for (const auto& kv : v.spec->params) out.append(kv.second);
                 return out;
               })
          .def("items",
               [](const ParamsView& v) {
                 py::list out;
                 for (const auto& kv : v.spec->params)
                   out.append(py::make_tuple(kv.first, kv.second));
                 return out;
               })
          .def(
              "get",
              [](const ParamsView& v, const std::string& k,
                 const py::object& fallback) -> py::object {
                const auto it = v.spec->params.find(k);
                return it == v.spec->params.end() ? fallback : py::float_(it->second);
              },
              py::arg("key"), py::arg("default") = py::none())
          .def("__eq__",
               [](const ParamsView& v, const py::object& other) {
                 if (py::isinstance<ParamsView>(other))
                   return v.spec->params == other.cast<ParamsView>().spec->params;
                 try {
                   return v.spec->params == other.cast<std::map<std::string, double>>();
                 } catch (const py::cast_error&) {
                   return false;
                 }
               })
          .def("__repr__",
               [](const ParamsView& v) { return std::string(py::repr(py::cast(v.spec->params))); });
  // isinstance(spec.params, collections.abc.MutableMapping), as for the dict it replaces
  py::module_::import("collections.abc").attr("MutableMapping").attr("register")(cls);
}

void BindSimCatalog(py::module_& m) {
  BindParamsView(m);
  py::class_<ObjectSpec>(
      m, "ObjectSpec",
      "What the simulated world needs to know about one object (MJCF fragments, task, "
      "bottleneck pose b^O in the object frame).")
      .def(py::init<>())
      .def_readwrite("name", &ObjectSpec::name)
      .def_readwrite("object_class", &ObjectSpec::object_class)
      .def_readwrite("task", &ObjectSpec::task)
      .def_readwrite("split", &ObjectSpec::split)
      .def_readwrite("mjcf_body", &ObjectSpec::mjcf_body)
      .def_readwrite("mjcf_assets", &ObjectSpec::mjcf_assets)
      .def_readwrite("free_joint", &ObjectSpec::free_joint)
      .def_readwrite("held_body", &ObjectSpec::held_body)
      .def_readwrite("held_in_gripper", &ObjectSpec::held_in_gripper)
      .def_readwrite("mjcf_world", &ObjectSpec::mjcf_world)
      .def_readwrite("bottleneck_in_object", &ObjectSpec::bottleneck_in_object)
      .def_readwrite("rotational_symmetry", &ObjectSpec::rotational_symmetry,
                     "1 none, n >= 2 n-fold, 0 continuous (about the object's z axis)")
      .def_property(
          "params",
          // The view keeps its spec alive (keep_alive<0, 1>).
          py::cpp_function([](ObjectSpec& s) { return ParamsView{&s}; }, py::keep_alive<0, 1>()),
          py::cpp_function([](ObjectSpec& s, const py::object& p) {
            s.params = py::isinstance<ParamsView>(p) ? p.cast<ParamsView>().spec->params
                                                     : p.cast<std::map<std::string, double>>();
          }),
          "Task parameters: a live mapping (spec.params[\"lift_height\"] = 0.3 changes the "
          "spec); assign a dict to replace them all")
      .def_readwrite("catalog_seed", &ObjectSpec::catalog_seed,
                     "seed of the procedural catalog it came from; None for a user object")
      .def("__repr__", [](const ObjectSpec& s) {
        return "ObjectSpec(name=" + std::string(py::repr(py::str(s.name))) +
               ", class=" + std::string(py::repr(py::str(s.object_class))) +
               ", task=" + std::string(py::repr(py::str(s.task))) +
               ", split=" + std::string(py::repr(py::str(s.split))) + ")";
      });

  py::class_<sim::Catalog>(m, "Catalog",
                           "The object catalog (procedural paper catalog plus user objects).")
      .def(py::init<>())
      .def_static("procedural", &sim::Catalog::Procedural, py::arg("seed") = 0,
                  "The 45-object paper catalog generated from `seed`.")
      .def("objects", &sim::Catalog::objects)
      .def("split", &sim::Catalog::Split, py::arg("split"))
      .def("names", &sim::Catalog::Names)
      .def("__contains__", &sim::Catalog::Contains)
      .def("__len__", [](const sim::Catalog& c) { return c.objects().size(); })
      .def("get", &sim::Catalog::Get, py::arg("name"),
           "Raises IndexError (listing close names) when unknown.")
      .def("add", &sim::Catalog::Add, py::arg("spec"));
  m.def("catalog_object", &LookUpObject, py::arg("name"), py::arg("catalog_seed") = 0,
        "The ObjectSpec of a procedural catalog object by name.");
  m.def("load_user_object", &sim::LoadUserObject, py::arg("spec_path"),
        "An ObjectSpec from a user JSON spec file (docs/objects.md); RuntimeError naming the "
        "file and the field when the spec is wrong.");
  m.def("resolve_objects", &sim::ResolveObjects, py::arg("items"), py::arg("catalog_seed") = 0,
        "ObjectSpecs of catalog names, split:NAME / split:all, spec .json files and directories "
        "of them, in order (every command's --objects). ValueError for an unknown name or path, "
        "RuntimeError for a bad spec.");
}

// An ObjectSpec from a name (procedural catalog), or the spec itself.
ObjectSpec SpecArg(const py::object& object, std::uint64_t catalog_seed) {
  if (object.is_none()) {
    ObjectSpec empty;
    empty.name = "empty";
    return empty;
  }
  if (py::isinstance<py::str>(object)) {
    // A catalog name or a spec path (the resolver of every --objects).
    const std::string item = object.cast<std::string>();
    std::vector<ObjectSpec> specs = sim::ResolveObjects({item}, catalog_seed);
    if (specs.size() != 1)
      throw py::value_error("World: object '" + item + "' selects " + std::to_string(specs.size()) +
                            " objects; expected one");
    return specs.front();
  }
  try {
    return object.cast<ObjectSpec>();
  } catch (const py::cast_error&) {
    throw py::value_error(
        "World: object: expected a catalog object name (str), an ObjectSpec or None (empty scene)");
  }
}

}  // namespace

void BindSim(py::module_& m) {
  BindSimCatalog(m);
  BindSimContent(
      m);  // tasks, demonstrator, collection, contact-sheet views (sim_catalog_bindings.h)

  py::enum_<GlBackend>(m, "GlBackend", "Headless OpenGL back-end.")
      .value("EGL", GlBackend::kEgl)
      .value("OSMESA", GlBackend::kOsmesa);
  m.def(
      "default_gl_backend", [] { return std::string(sim::GlBackendName(sim::DefaultGlBackend())); },
      "RARBOT_GL when set ('egl' or 'osmesa'), else 'egl'.");

  py::class_<sim::GripperConfig>(m, "GripperConfig")
      .def(py::init<>())
      .def_readwrite("finger_length", &sim::GripperConfig::finger_length)
      .def_readwrite("max_opening", &sim::GripperConfig::max_opening)
      .def_readwrite("finger_kp", &sim::GripperConfig::finger_kp)
      .def_readwrite("finger_force", &sim::GripperConfig::finger_force)
      .def_readwrite("palm_mass", &sim::GripperConfig::palm_mass)
      .def_readwrite("finger_mass", &sim::GripperConfig::finger_mass)
      .def_readwrite("weld_timeconst", &sim::GripperConfig::weld_timeconst);

  py::class_<WorldConfig>(m, "WorldConfig",
                          "Scene, camera, randomisation and rendering settings of a World.")
      .def(py::init<>())
      .def_readwrite("table_height", &WorldConfig::table_height)
      .def_readwrite("start_height", &WorldConfig::start_height)
      .def_readwrite("table_half_x", &WorldConfig::table_half_x)
      .def_readwrite("table_half_y", &WorldConfig::table_half_y)
      .def_readwrite("table_fill", &WorldConfig::table_fill)
      .def_readwrite("wrist_camera", &WorldConfig::wrist_camera)
      .def_readwrite("wrist_camera_offset", &WorldConfig::wrist_camera_offset,
                     "Wrist camera origin in E (m).")
      .def_readwrite("third_person_camera", &WorldConfig::third_person_camera)
      .def_readwrite("physics_dt", &WorldConfig::physics_dt)
      .def_readwrite("gripper", &WorldConfig::gripper)
      .def_readwrite("object_x_range", &WorldConfig::object_x_range)
      .def_readwrite("object_y_range", &WorldConfig::object_y_range)
      .def_readwrite("object_yaw_range", &WorldConfig::object_yaw_range)
      .def_readwrite("settle_time", &WorldConfig::settle_time)
      .def_readwrite("shadows", &WorldConfig::shadows)
      .def_readwrite("offsamples", &WorldConfig::offsamples)
      .def_readwrite("shadow_size", &WorldConfig::shadow_size);
  m.def(
      "wrist_camera_position",
      [](const Pose4& ee, const WorldConfig& config) {
        return Eigen::Vector3d(sim::WristCameraPosition(ee, config));
      },
      py::arg("ee"), py::arg("config") = WorldConfig{},
      "World position [3] of the wrist camera with the end-effector at `ee` (its offset in E "
      "taken through the pose; wrist_camera_position(Pose4(0, 0, 0, 0)) is the camera in the "
      "end-effector's yaw frame).");

  py::class_<sim::ObjectPlacement>(m, "ObjectPlacement",
                                   "Object frame on the table: (x, y) and yaw theta.")
      .def(py::init([](double x, double y, double theta) {
             return sim::ObjectPlacement{x, y, theta};
           }),
           py::arg("x") = 0.0, py::arg("y") = 0.0, py::arg("theta") = 0.0)
      .def_readwrite("x", &sim::ObjectPlacement::x)
      .def_readwrite("y", &sim::ObjectPlacement::y)
      .def_readwrite("theta", &sim::ObjectPlacement::theta)
      .def("__repr__", [](const sim::ObjectPlacement& p) {
        return "ObjectPlacement(x=" + std::to_string(p.x) + ", y=" + std::to_string(p.y) +
               ", theta=" + std::to_string(p.theta) + ")";
      });

  py::class_<World, py::smart_holder>(m, "World",
                                      "The MuJoCo tabletop world. object: a catalog name, an "
                                      "ObjectSpec, or None for the empty scene. "
                                      "Not thread-safe: one per thread.")
      .def(py::init(
               [](const py::object& object, const WorldConfig& config, std::uint64_t catalog_seed) {
                 return std::make_shared<World>(SpecArg(object, catalog_seed), config);
               }),
           py::arg("object") = py::none(), py::arg("config") = WorldConfig{},
           py::arg("catalog_seed") = 0)
      .def_static("build_mjcf", &World::BuildMjcf, py::arg("object"),
                  py::arg("config") = WorldConfig{})
      .def("reset", &World::Reset, py::arg("seed"), py::call_guard<py::gil_scoped_release>(),
           "Reproducible episode start: object at a random placement from `seed`, held object "
           "grasped.")
      .def("reset_to", &World::ResetTo, py::arg("placement"),
           py::call_guard<py::gil_scoped_release>())
      .def("step", &World::Step, py::arg("n") = 1, py::call_guard<py::gil_scoped_release>())
      .def("forward", &World::Forward)
      .def_property_readonly("time", &World::time)
      .def_property_readonly("dt", &World::dt)
      .def("ee_pose", &World::EePose)
      .def(
          "gripper_pose", [](const World& w) { return Matrix(w.GripperPose()); }, "T_WE, 4x4.")
      .def("mocap_pose", [](const World& w) { return Matrix(w.MocapPose()); })
      .def(
          "set_mocap_pose",
          [](World& w, const py::object& T) { w.SetMocapPose(FromMatrix(T, "set_mocap_pose: T")); },
          py::arg("T"))
      .def(
          "teleport_gripper",
          [](World& w, const py::object& T) {
            w.TeleportGripper(FromMatrix(T, "teleport_gripper: T"));
          },
          py::arg("T"))
      .def("set_gripper_command", &World::SetGripperCommand, py::arg("command"))
      .def_property_readonly("gripper_command", &World::GripperCommand)
      .def_property_readonly("gripper_opening", &World::GripperOpening)
      .def("start_pose", &World::StartPose)
      .def(
          "camera_pose",
          [](const World& w, const std::string& c) { return Matrix(w.CameraPose(c)); },
          py::arg("camera"), "4x4 pose of a MuJoCo camera frame (x right, y up, looking along -z).")
      .def_property_readonly("has_object", &World::has_object)
      .def_property_readonly("has_held", &World::has_held)
      .def("object_pose", &World::ObjectPose4, "4-DoF pose (x, y, z, yaw) of the object frame.")
      .def("object_pose_matrix", [](const World& w) { return Matrix(w.ObjectPose()); })
      .def_property_readonly("placement", &World::placement)
      .def(
          "body_pose", [](const World& w, const std::string& n) { return Matrix(w.BodyPose(n)); },
          py::arg("name"))
      .def("site_position", &World::SitePosition, py::arg("name"))
      .def("joint_position", &World::JointPosition, py::arg("name"))
      .def("joint_velocity", &World::JointVelocity, py::arg("name"))
      .def("in_contact", &World::InContact, py::arg("a"), py::arg("b") = "",
           py::arg("subtree") = true)
      .def("contact_force", &World::ContactForce, py::arg("a"), py::arg("b"))
      .def(
          "workspace",
          [](const World& w, double margin) {
            const auto box = w.Workspace(margin);
            return py::make_tuple(Vec3(box.min()), Vec3(box.max()));
          },
          py::arg("margin") = 0.05, "(min xyz, max xyz) of the end-effector workspace box.")
      .def_property_readonly("table_height", &World::table_height)
      .def_property_readonly(
          "table_half_extents",
          [](const World& w) { return py::make_tuple(w.table_half_x(), w.table_half_y()); })
      .def_property_readonly("config", &World::config)
      .def_property_readonly("object", &World::object)
      .def_property_readonly("mjcf", &World::mjcf);

  py::class_<Renderer, py::smart_holder>(
      m, "Renderer",
      "Headless renderer for one World (backend 'egl' or 'osmesa'; '' = RARBOT_GL or egl). "
      "The OpenGL context belongs to the creating thread: use the Renderer on that thread.")
      .def(py::init([](const World& world, const std::string& backend) {
             return std::make_shared<Renderer>(world, BackendArg(backend));
           }),
           py::arg("world"), py::arg("backend") = "")
      .def_property_readonly(
          "backend", [](const Renderer& r) { return std::string(sim::GlBackendName(r.backend())); })
      .def(
          "render",
          [](Renderer& r, World& w, const std::string& camera, int height, int width) {
            RgbdImage im;
            {
              py::gil_scoped_release release;
              im = r.Render(w, camera, height, width);
            }
            return RgbDepth(im);
          },
          py::arg("world"), py::arg("camera"), py::arg("height"), py::arg("width"),
          "(rgb uint8 (H, W, 3), depth float32 (H, W) metres) of a named camera.")
      .def(
          "render_wrist", [](Renderer& r, World& w) { return RgbDepth(r.RenderWrist(w)); },
          py::arg("world"))
      .def(
          "render_third_person",
          [](Renderer& r, World& w) { return RgbDepth(r.RenderThirdPerson(w)); }, py::arg("world"));

  py::class_<sim::SimRobotConfig>(m, "SimRobotConfig",
                                  "Speed limits, tolerances and timeouts of SimRobot.")
      .def(py::init<>())
      .def_readwrite("max_linear_speed", &sim::SimRobotConfig::max_linear_speed)
      .def_readwrite("max_angular_speed", &sim::SimRobotConfig::max_angular_speed)
      .def_readwrite("position_tolerance", &sim::SimRobotConfig::position_tolerance)
      .def_readwrite("angle_tolerance", &sim::SimRobotConfig::angle_tolerance)
      .def_readwrite("settle_timeout", &sim::SimRobotConfig::settle_timeout)
      .def_readwrite("settle_speed", &sim::SimRobotConfig::settle_speed)
      .def_readwrite("workspace_margin", &sim::SimRobotConfig::workspace_margin)
      .def_readwrite("gripper_timeout", &sim::SimRobotConfig::gripper_timeout)
      .def_readwrite("gripper_settle_speed", &sim::SimRobotConfig::gripper_settle_speed);

  py::class_<SimRobot, Robot, py::smart_holder>(
      m, "SimRobot",
      "The Robot interface on a simulated World: usable wherever a rarbot._core.Robot is expected.")
      .def(py::init([](std::shared_ptr<World> world, std::shared_ptr<Renderer> renderer,
                       const sim::SimRobotConfig& config) {
             if (!world) throw py::value_error("SimRobot: world: expected a World, got None");
             if (!renderer) renderer = std::make_shared<Renderer>(*world);
             return std::make_shared<SimRobot>(world, renderer, config);
           }),
           py::arg("world"), py::arg("renderer") = nullptr,
           py::arg("config") = sim::SimRobotConfig{})
      .def_property_readonly("world", &SimRobot::world_ptr)
      .def_property_readonly("renderer", &SimRobot::renderer_ptr)
      .def_property_readonly("config", &SimRobot::config)
      .def_property_readonly("last_motion_time", &SimRobot::last_motion_time)
      .def(
          "observe_arrays", [](SimRobot& r) { return RgbDepth(r.observe()); },
          "observe() as (rgb uint8 (H, W, 3), depth float32 (H, W)).")
      .def("wait", &SimRobot::Wait, py::arg("seconds"), py::call_guard<py::gil_scoped_release>(),
           "Steps physics for `seconds` holding the current targets.")
      .def(
          "record",
          [](SimRobot& r, std::shared_ptr<sim::VideoRecorder> video, double fps) {
            if (!video) {
              r.SetStepCallback(nullptr, 1);
              return;
            }
            if (!(fps > 0))
              throw py::value_error("SimRobot.record: fps: expected > 0, got " +
                                    std::to_string(fps));
            const int period =
                std::max(1, static_cast<int>(std::lround(1.0 / (fps * r.world().dt()))));
            World* world = &r.world();
            Renderer* renderer = &r.renderer();
            r.SetStepCallback([video, world, renderer] { video->Capture(*world, *renderer); },
                              period);
          },
          py::arg("video"), py::arg("fps") = 30.0,
          "Captures a video frame every 1/fps s of simulated time during commands (None stops).")
      .def(
          "move_to_matrix",
          [](SimRobot& r, const py::object& T) {
            const SE3 target = FromMatrix(T, "move_to_matrix: T");
            py::gil_scoped_release release;
            return r.MoveToSE3(target);
          },
          py::arg("T"), "Blocking motion to a full SE(3) end-effector pose (4x4).")
      .def(
          "hand_step",
          [](SimRobot& r, const py::object& T, double gripper, double dt) {
            const SE3 target = FromMatrix(T, "hand_step: pose");
            py::gil_scoped_release release;
            return r.HandStep(target, gripper, dt);
          },
          py::arg("pose"), py::arg("gripper"), py::arg("dt"),
          "Teach mode's hand: moves the arm to `pose` (4x4 T_WE) over dt s of physics, the "
          "gripper commanded to `gripper`; a failure outside teach mode.");
  m.def(
      "sim_scripted_hand",
      [](SimRobot& r, const std::string& phase, double dt) {
        sim::HandPath hand;
        try {
          py::gil_scoped_release release;
          hand = sim::ScriptedHand(r.world(), r.world().MocapPose(), phase, dt);
        } catch (const std::invalid_argument& e) {
          throw py::value_error(e.what());
        }
        const auto n = static_cast<py::ssize_t>(hand.size());
        py::array_t<double> poses({n, py::ssize_t{4}, py::ssize_t{4}});
        py::array_t<double> gripper(n);
        for (py::ssize_t i = 0; i < n; ++i) {
          for (int a = 0; a < 4; ++a)
            for (int b = 0; b < 4; ++b)
              poses.mutable_at(i, a, b) = hand.pose[static_cast<size_t>(i)].matrix()(a, b);
          gripper.mutable_at(i) = hand.gripper[static_cast<size_t>(i)];
        }
        return py::make_tuple(poses, gripper, hand.dt);
      },
      py::arg("robot"), py::arg("phase"), py::arg("dt") = 0.05,
      "The simulator's scripted hand from the arm's current pose: phase 'bottleneck' (to b^W) or "
      "'demonstrate' (the expert's task); returns (poses f64[N, 4, 4], gripper f64[N], dt).");

  py::class_<sim::VideoConfig>(m, "VideoConfig", "Frame rate and panel height of VideoRecorder.")
      .def(py::init<>())
      .def_readwrite("fps", &sim::VideoConfig::fps)
      .def_readwrite("panel_height", &sim::VideoConfig::panel_height);

  py::class_<sim::VideoRecorder, py::smart_holder>(
      m, "VideoRecorder",
      "Writes [wrist RGB | wrist depth | third person] frames to .mp4 or a PNG directory.")
      .def(py::init([](const std::filesystem::path& path, double fps, int panel_height) {
             return std::make_shared<sim::VideoRecorder>(path, sim::VideoConfig{fps, panel_height});
           }),
           py::arg("path"), py::arg("fps") = sim::VideoConfig{}.fps,
           py::arg("panel_height") = sim::VideoConfig{}.panel_height)
      .def("capture", &sim::VideoRecorder::Capture, py::arg("world"), py::arg("renderer"),
           py::call_guard<py::gil_scoped_release>())
      .def("close", &sim::VideoRecorder::Close)
      .def_property_readonly("frames", &sim::VideoRecorder::frames)
      .def_property_readonly("path", &sim::VideoRecorder::path);
}

}  // namespace rarbot::bindings
