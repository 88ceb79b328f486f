// Python bindings for the deployment runtime (cpp/include/rarbot/runtime/): the configs, the
// exact feature index (numpy in/out) and Runtime, whose episodes run with the GIL released (a
// Python robot driver re-acquires it inside its overrides through the Robot trampoline).
#include "rarbot/runtime/runtime.h"
#if defined(RARBOT_HAS_sim)
#include "rarbot/runtime/image_fit.h"
#include "rarbot/runtime/judged_episode.h"
#include "rarbot/runtime/replay.h"
#endif

#include <pybind11/numpy.h>
#include <pybind11/pybind11.h>
#include <pybind11/stl.h>
#include <pybind11/stl/filesystem.h>

#include <memory>
#include <optional>
#include <string>

#include "bindings.h"
#include "numpy_checks.h"
#include "rarbot/runtime/adapters.h"

namespace py = pybind11;

namespace rarbot::bindings {
namespace {

using namespace rarbot::runtime;

py::object JsonToPython(const nlohmann::json& j) {
  return py::module_::import("json").attr("loads")(j.dump());
}

py::array_t<double> Vec3ToNumpy(const Vec3& v) {
  py::array_t<double> a(3);
  for (int i = 0; i < 3; ++i) a.mutable_at(i) = v[i];
  return a;
}

Vec3 Vec3FromPython(const py::handle& obj, const char* field) {
  auto a = py::array_t<double, py::array::c_style | py::array::forcecast>::ensure(obj);
  if (!a || a.ndim() != 1 || a.shape(0) != 3)
    throw py::value_error(std::string("SafetyLimits.") + field + ": expected 3 numbers (x, y, z)");
  return {a.at(0), a.at(1), a.at(2)};
}

std::unique_ptr<ExactCosineIndex> MakeIndex(const py::array& features, const py::array& row_demo) {
  auto f = py::array_t<float, py::array::c_style | py::array::forcecast>::ensure(features);
  auto r = py::array_t<int, py::array::c_style | py::array::forcecast>::ensure(row_demo);
  if (!f || f.ndim() != 2)
    throw py::value_error("ExactCosineIndex: features must be a float32 array of shape (N, D)");
  if (!r || r.ndim() != 1 || r.shape(0) != f.shape(0))
    throw py::value_error("ExactCosineIndex: row_demo must be an int array of shape (" +
                          std::to_string(f.shape(0)) + ",)");
  RowMajorMatrixXf m = Eigen::Map<const RowMajorMatrixXf>(f.data(), f.shape(0), f.shape(1));
  std::vector<int> rd(r.data(), r.data() + r.shape(0));
  try {
    return std::make_unique<ExactCosineIndex>(std::move(m), std::move(rd));
  } catch (const std::invalid_argument& e) {
    throw py::value_error(e.what());
  }
}

py::tuple Search(const ExactCosineIndex& index, const py::array& query, int k) {
  auto q = py::array_t<float, py::array::c_style | py::array::forcecast>::ensure(query);
  if (!q || q.ndim() != 1 || q.shape(0) != index.Dim())
    throw py::value_error("ExactCosineIndex.search: query must have shape (" +
                          std::to_string(index.Dim()) + ",)");
  if (k < 1) throw py::value_error("ExactCosineIndex.search: k must be >= 1");
  std::vector<SearchHit> hits(static_cast<std::size_t>(k));
  int n = 0;
  {
    py::gil_scoped_release release;
    n = index.Search(std::span<const float>(q.data(), static_cast<std::size_t>(q.shape(0))), k,
                     hits);
  }
  py::array_t<int> rows(n), demos(n);
  py::array_t<float> scores(n);
  for (int i = 0; i < n; ++i) {
    rows.mutable_at(i) = hits[size_t(i)].row;
    demos.mutable_at(i) = hits[size_t(i)].demo;
    scores.mutable_at(i) = hits[size_t(i)].score;
  }
  return py::make_tuple(rows, demos, scores);
}

}  // namespace

void BindRuntime(py::module_& m) {
  py::class_<RegistrationConfig>(
      m, "RegistrationConfig",
      "Fine alignment by image registration after the network's stop (ECC on depth + the "
      "object's grey level; registration.h): camera model, steps, trust limits, ECC settings.")
      .def(py::init<>())
      .def_readwrite("enabled", &RegistrationConfig::enabled)
      .def_readwrite("fovy_deg", &RegistrationConfig::fovy_deg)
      .def_readwrite("camera_x_m", &RegistrationConfig::camera_x_m)
      .def_readwrite("camera_y_m", &RegistrationConfig::camera_y_m)
      .def_readwrite("max_iterations", &RegistrationConfig::max_iterations)
      .def_readwrite("gain", &RegistrationConfig::gain)
      .def_readwrite("stop_translation_m", &RegistrationConfig::stop_translation_m)
      .def_readwrite("stop_rotation_rad", &RegistrationConfig::stop_rotation_rad)
      .def_readwrite("min_correlation", &RegistrationConfig::min_correlation)
      .def_readwrite("max_translation_m", &RegistrationConfig::max_translation_m)
      .def_readwrite("max_rotation_rad", &RegistrationConfig::max_rotation_rad)
      .def_readwrite("pyramid_levels", &RegistrationConfig::pyramid_levels)
      .def_readwrite("ecc_iterations", &RegistrationConfig::ecc_iterations)
      .def_readwrite("ecc_epsilon", &RegistrationConfig::ecc_epsilon)
      .def_readwrite("gaussian_filter_size", &RegistrationConfig::gaussian_filter_size)
      .def_readwrite("grey_weight", &RegistrationConfig::grey_weight);

  py::class_<Registration>(m, "Registration", "The result of register_to_goal.")
      .def_readonly("ok", &Registration::ok)
      .def_readonly("displacement", &Registration::displacement)
      .def_readonly("correlation", &Registration::correlation)
      .def_readonly("reason", &Registration::reason)
      .def("__repr__", [](const Registration& r) {
        return "Registration(ok=" + std::string(r.ok ? "True" : "False") +
               ", displacement=" + ToString(r.displacement) +
               ", correlation=" + std::to_string(r.correlation) + ", reason='" + r.reason + "')";
      });

  m.def(
      "register_to_goal",
      [](const RgbdImage& live, const RgbdImage& goal, const RegistrationConfig& config,
         bool rotate) {
        try {
          py::gil_scoped_release release;
          return RegisterToGoal(live, goal, config, rotate);
        } catch (const std::invalid_argument& e) {
          throw py::value_error(e.what());
        }
      },
      py::arg("live"), py::arg("goal"), py::arg("config") = RegistrationConfig{},
      py::arg("rotate") = true,
      "d^E from the live view to the goal view by ECC registration (rotate=False: translation "
      "only, for continuously symmetric objects). ValueError for images of different sizes, "
      "images that are not observations (check_observation) or an invalid config.");

  py::class_<AlignConfig>(m, "AlignConfig", "Alignment phase of Algorithm 2 (servo loop) settings.")
      .def(py::init<>())
      .def_readwrite("gain", &AlignConfig::gain)
      .def_readwrite("max_step_m", &AlignConfig::max_step_m)
      .def_readwrite("max_step_rad", &AlignConfig::max_step_rad)
      .def_readwrite("stop_translation_m", &AlignConfig::stop_translation_m)
      .def_readwrite("stop_rotation_rad", &AlignConfig::stop_rotation_rad)
      .def_readwrite("max_iterations", &AlignConfig::max_iterations)
      .def_readwrite("rotation_settle_iterations", &AlignConfig::rotation_settle_iterations)
      .def_readwrite("time_limit_s", &AlignConfig::time_limit_s)
      .def_readwrite("retrieve_every_iteration", &AlignConfig::retrieve_every_iteration)
      .def_readwrite("refine", &AlignConfig::refine);

  py::class_<SafetyLimits>(m, "SafetyLimits",
                           "Workspace box, speed/acceleration limits and watchdog of the runtime.")
      .def(py::init<>())
      .def_property(
          "workspace_min", [](const SafetyLimits& l) { return Vec3ToNumpy(l.workspace_min); },
          [](SafetyLimits& l, const py::object& v) {
            l.workspace_min = Vec3FromPython(v, "workspace_min");
          })
      .def_property(
          "workspace_max", [](const SafetyLimits& l) { return Vec3ToNumpy(l.workspace_max); },
          [](SafetyLimits& l, const py::object& v) {
            l.workspace_max = Vec3FromPython(v, "workspace_max");
          })
      .def_readwrite("max_linear_speed", &SafetyLimits::max_linear_speed)
      .def_readwrite("max_angular_speed", &SafetyLimits::max_angular_speed)
      .def_readwrite("max_linear_accel", &SafetyLimits::max_linear_accel)
      .def_readwrite("max_angular_accel", &SafetyLimits::max_angular_accel)
      .def_readwrite("watchdog_s", &SafetyLimits::watchdog_s);

  py::class_<IndexConfig>(m, "IndexConfig",
                          "Retrieval index: 'exact' (cosine scan) or FAISS ('faiss-hnsw', "
                          "'faiss-ivf', when this build has FAISS) and their knobs.")
      .def(py::init<>())
      .def_property(
          "kind", [](const IndexConfig& c) { return std::string(IndexKindName(c.kind)); },
          [](IndexConfig& c, const std::string& name) {
            try {
              c.kind = IndexKindFromName(name);
            } catch (const std::invalid_argument& e) {
              throw py::value_error(std::string("IndexConfig.kind: ") + e.what());
            }
          })
      .def_property(
          "hnsw_m", [](const IndexConfig& c) { return c.faiss.hnsw_m; },
          [](IndexConfig& c, int v) { c.faiss.hnsw_m = v; })
      .def_property(
          "hnsw_ef_construction", [](const IndexConfig& c) { return c.faiss.hnsw_ef_construction; },
          [](IndexConfig& c, int v) { c.faiss.hnsw_ef_construction = v; })
      .def_property(
          "hnsw_ef_search", [](const IndexConfig& c) { return c.faiss.hnsw_ef_search; },
          [](IndexConfig& c, int v) { c.faiss.hnsw_ef_search = v; })
      .def_property(
          "ivf_nlist", [](const IndexConfig& c) { return c.faiss.ivf_nlist; },
          [](IndexConfig& c, int v) { c.faiss.ivf_nlist = v; })
      .def_property(
          "ivf_nprobe", [](const IndexConfig& c) { return c.faiss.ivf_nprobe; },
          [](IndexConfig& c, int v) { c.faiss.ivf_nprobe = v; })
      .def_readwrite("allow_demos_without_features", &IndexConfig::allow_demos_without_features);
  m.def("faiss_available", &FaissAvailable, "Whether this build has the FAISS index.");

  py::class_<RuntimeConfig>(m, "RuntimeConfig",
                            "Runtime settings: align, safety, index, replay on/off, SIGINT "
                            "handling.")
      .def(py::init<>())
      .def_readwrite("align", &RuntimeConfig::align)
      .def_readwrite("safety", &RuntimeConfig::safety)
      .def_readwrite("index", &RuntimeConfig::index)
      .def_readwrite("replay", &RuntimeConfig::replay)
      .def_readwrite("handle_sigint", &RuntimeConfig::handle_sigint)
      .def_readwrite("intra_op_threads", &RuntimeConfig::intra_op_threads);

  py::class_<ExactCosineIndex>(
      m, "ExactCosineIndex",
      "Exact cosine retrieval index: one matrix-vector pass per query, then top-k. search is "
      "thread-safe (it runs with the GIL released).")
      .def(py::init(&MakeIndex), py::arg("features"), py::arg("row_demo"))
      .def("search", &Search, py::arg("query"), py::arg("k") = 1,
           "Returns (rows int32[k], demos int32[k], scores float32[k]), best first.")
      .def_property_readonly("size", &ExactCosineIndex::Size)
      .def_property_readonly("dim", &ExactCosineIndex::Dim);

  py::class_<Runtime>(m, "Runtime",
                      "Algorithm 2 (retrieve, align, replay) on any rarbot._core.Robot.")
      .def_static(
          "load",
          [](const std::filesystem::path& buffer, const std::filesystem::path& align_model,
             const std::filesystem::path& encoder_model, const RuntimeConfig& config) {
            try {
              py::gil_scoped_release release;  // an approximate index over a large buffer
              return Runtime::Load({buffer, align_model, encoder_model}, config);
            } catch (const std::invalid_argument& e) {
              throw py::value_error(e.what());
            }
          },
          py::arg("buffer"), py::arg("align_model"), py::arg("encoder_model"),
          py::arg("config") = RuntimeConfig{},
          "Loads the memory buffer, the encoder and alignment TorchScript exports; checks they "
          "agree.")
      .def(
          "run_episode",
          [](Runtime& rt, Robot& robot, int episode) {
            EpisodeRecord record;
            {
              py::gil_scoped_release release;
              record = rt.RunEpisode(robot, episode);
            }
            return JsonToPython(ToJson(record));
          },
          py::arg("robot"), py::arg("episode") = 0,
          "Runs one episode (GIL released) and returns its record as a dict (the JSON-lines "
          "schema).")
      .def(
          "run_judged_episode",
          [](Runtime& rt, Robot& robot, int episode, std::uint64_t seed,
             std::optional<double> settle_s) {
            EpisodeRecord record;
            {
              py::gil_scoped_release release;
              rt.SetSafetyLimits(LimitsForRobot(rt.config().safety, robot.info()));
              JudgedEpisodeOptions options;  // settle_s None: its default
              if (settle_s) options.settle_s = *settle_s;
              record = RunJudgedEpisode(rt, robot, episode, seed, options);
            }
            return JsonToPython(ToJson(record));
          },
          py::arg("robot"), py::arg("episode") = 0, py::arg("seed") = 0,
          py::arg("settle_s") = std::nullopt,
          "One benchmark episode on any robot (GIL released): the workspace box from "
          "robot.info(); with episode control (a simulator) the scene reset from `seed`, "
          "settle_s of physics (None: JudgedEpisodeOptions' default) and the task's verdict in "
          "record['extra'] (task_success, task_progress, task_detail).")
      .def("set_safety_limits", &Runtime::SetSafetyLimits, py::arg("limits"))
      .def(
          "check_catalog_seed",
          [](const Runtime& rt, std::uint64_t seed) {
            try {
              CheckCatalogSeed(rt.memory(), seed);
            } catch (const std::invalid_argument& e) {
              throw py::value_error(e.what());
            }
          },
          py::arg("catalog_seed"),
          "ValueError naming the first demo collected on another procedural catalog seed "
          "(demos that recorded none are not checked).")
      .def_property_readonly("num_demos",
                             [](const Runtime& rt) { return rt.memory().demos.size(); })
      .def_property_readonly("num_features",
                             [](const Runtime& rt) { return rt.memory().index->Size(); })
      .def_property_readonly("index_kind",
                             [](const Runtime& rt) { return rt.memory().index->Kind(); })
      .def_property_readonly(
          "demos_without_features",
          [](const Runtime& rt) { return rt.memory().demos_without_features; },
          "Demos of the buffer left out of retrieval for lack of features "
          "(IndexConfig.allow_demos_without_features; empty otherwise).")
      .def_property_readonly("demo_objects", [](const Runtime& rt) {
        std::vector<std::string> out;
        for (const auto& d : rt.memory().demos) out.push_back(d.object_id);
        return out;
      });

  m.def(
      "fit_observation",
      [](const RgbdImage& image, const std::optional<CameraModel>& camera, int height, int width) {
        FittedObservation fit;
        try {
          py::gil_scoped_release release;
          fit = FitObservation(image, camera, height, width);
        } catch (const std::invalid_argument& e) {
          throw py::value_error(e.what());
        }
        return py::make_tuple(fit.image, fit.camera);
      },
      py::arg("image"), py::arg("camera"), py::arg("height"), py::arg("width"),
      "A driver's RGB-D image at the model's size: centre-cropped to its aspect ratio, RGB "
      "resized by area, depth by nearest neighbour; returns (image, camera model at that size "
      "or None).");
  m.def(
      "replay_trajectory",
      [](Robot& robot, const py::object& twists, const py::object& gripper, double dt,
         const std::optional<SafetyLimits>& limits) {
        const auto xi = Float64WithShape(twists, "replay_trajectory: twists", {kAnySize, 6},
                                         "(T, 6) = (vx, vy, vz, wx, wy, wz) per step");
        const auto g = Float64WithShape(gripper, "replay_trajectory: gripper", {xi.shape(0)},
                                        "(T,) gripper commands, one per twist");
        if (!(dt > 0)) throw py::value_error("replay_trajectory: dt: expected > 0 s");
        DemoTrajectory trajectory;
        trajectory.dt = dt;
        for (py::ssize_t i = 0; i < xi.shape(0); ++i) {
          const double* r = xi.data() + 6 * i;
          trajectory.twist.push_back({Vec3(r[0], r[1], r[2]), Vec3(r[3], r[4], r[5])});
          trajectory.gripper.push_back(g.data()[i]);
        }
        EpisodeRecord record;
        Status status;
        {
          py::gil_scoped_release release;
          const SafetyLimits lim =
              LimitsForRobot(limits.value_or(RuntimeConfig{}.safety), robot.info());
          status = Replay(robot, trajectory, lim, record);
          if (!status.ok()) robot.stop();
        }
        py::dict out;
        out["outcome"] = std::string(OutcomeName(status.outcome));
        out["detail"] = status.detail;
        out["replay_steps"] = record.replay_steps;
        out["replay_clipped_steps"] = record.replay_clipped_steps;
        out["replay_max_clip"] = record.replay_max_clip;
        return out;
      },
      py::arg("robot"), py::arg("twists"), py::arg("gripper"), py::arg("dt"),
      py::arg("limits") = std::nullopt,
      "The runtime's replay phase alone (GIL released): streams the twists from where the arm "
      "is, every one checked against the safety limits (the workspace box from robot.info()); "
      "a failure stops the arm. Returns outcome, detail and the replay counters.");
  m.def("request_interrupt", &RequestInterrupt, "Asks running episodes to stop (as SIGINT does).");
  m.def("clear_interrupt", &ClearInterrupt);
  m.def("interrupt_requested", &InterruptRequested);
}

}  // namespace rarbot::bindings
