// Python bindings for the deployment runtime (cpp/include/rarbot/runtime/): the configs, the
// exact feature index (numpy in/out), Runtime and the baselines' policies (policy.h: TorchScript
// BC, VINN, PolicyRunner), whose episodes run with the GIL released (a Python robot driver
// re-acquires it inside its overrides through the Robot trampoline).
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
#include "rarbot/runtime/policy.h"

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

// One judged episode of any runner with the GIL released, its record as a dict.
py::object JudgedEpisode(const EpisodeRunner& run, Robot& robot, int episode, std::uint64_t seed,
                         std::optional<double> settle_s) {
  EpisodeRecord record;
  {
    py::gil_scoped_release release;
    JudgedEpisodeOptions options;  // settle_s None: its default
    if (settle_s) options.settle_s = *settle_s;
    record = RunJudgedEpisode(run, robot, episode, seed, options);
  }
  return JsonToPython(ToJson(record));
}

std::filesystem::path PathOrEmpty(const std::optional<std::filesystem::path>& p) {
  return p.value_or(std::filesystem::path());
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

  py::class_<StateRetrievalConfig>(
      m, "StateRetrievalConfig",
      "Retrieval by the robot's state: filter 'off', 'holding' (holding / empty) or "
      "'holding-width' (also the fingers' width within width_tolerance_m).")
      .def(py::init<>())
      .def_property(
          "filter",
          [](const StateRetrievalConfig& c) { return std::string(StateFilterName(c.filter)); },
          [](StateRetrievalConfig& c, const std::string& name) {
            try {
              c.filter = StateFilterFromName(name);
            } catch (const std::invalid_argument& e) {
              throw py::value_error(std::string("StateRetrievalConfig.filter: ") + e.what());
            }
          })
      .def_readwrite("width_tolerance_m", &StateRetrievalConfig::width_tolerance_m);

  py::class_<ObjectTopConfig>(m, "ObjectTopConfig",
                              "How find_object_top tells the object from the table in a depth "
                              "image (object_height.h).")
      .def(py::init<>())
      .def_readwrite("min_above_table_m", &ObjectTopConfig::min_above_table_m)
      .def_readwrite("percentile", &ObjectTopConfig::percentile)
      .def_readwrite("min_pixels", &ObjectTopConfig::min_pixels);

  py::class_<ObjectTop>(m, "ObjectTop", "The object's top in a wrist view (find_object_top).")
      .def_readonly("table_depth_m", &ObjectTop::table_depth_m)
      .def_readonly("top_depth_m", &ObjectTop::top_depth_m)
      .def_readonly("pixels", &ObjectTop::pixels);

  m.def(
      "find_object_top",
      [](const RgbdImage& image, const ObjectTopConfig& config) {
        try {
          py::gil_scoped_release release;
          return FindObjectTop(image, config);
        } catch (const std::invalid_argument& e) {
          throw py::value_error(e.what());
        }
      },
      py::arg("image"), py::arg("config") = ObjectTopConfig{},
      "The object's top in a wrist view from depth alone (the view's most common depth is the "
      "table), or None when too few pixels stand above the table. ValueError for an image that "
      "is not an observation or an invalid config.");

  py::class_<HeightConfig>(
      m, "HeightConfig",
      "Alignment's height step after the stop: move along z by the bottleneck view's object top "
      "minus the live view's (servo_loop.h HeightConfig).")
      .def(py::init<>())
      .def_readwrite("enabled", &HeightConfig::enabled)
      .def_readwrite("min_shift_m", &HeightConfig::min_shift_m)
      .def_readwrite("max_shift_m", &HeightConfig::max_shift_m)
      .def_readwrite("floor_margin_m", &HeightConfig::floor_margin_m)
      .def_readwrite("top", &HeightConfig::top);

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
      .def_readwrite("refine", &AlignConfig::refine)
      .def_readwrite("height", &AlignConfig::height,
                     "HeightConfig: the object-height step after the stop (off by default)")
      .def_readwrite("state", &AlignConfig::state,
                     "StateRetrievalConfig: retrieval among the demos that started in the robot's "
                     "gripper state");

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

  py::class_<CallDeadlines>(m, "CallDeadlines",
                            "Wall-clock deadlines of the runtime's call guard (seconds): a call "
                            "past its deadline ends the episode as a watchdog stop.")
      .def(py::init<>())
      .def_readwrite("query_s", &CallDeadlines::query_s)
      .def_readwrite("observe_s", &CallDeadlines::observe_s)
      .def_readwrite("motion_s", &CallDeadlines::motion_s)
      .def_readwrite("twist_margin_s", &CallDeadlines::twist_margin_s);

  py::class_<RuntimeConfig>(m, "RuntimeConfig",
                            "Runtime settings: align, safety, index, replay on/off, SIGINT "
                            "handling.")
      .def(py::init<>())
      .def_readwrite("align", &RuntimeConfig::align)
      .def_readwrite("safety", &RuntimeConfig::safety)
      .def_readwrite("index", &RuntimeConfig::index)
      .def_readwrite("replay", &RuntimeConfig::replay)
      .def_readwrite("deadlines", &RuntimeConfig::deadlines)
      .def_readwrite("handle_sigint", &RuntimeConfig::handle_sigint)
      .def_readwrite("intra_op_threads", &RuntimeConfig::intra_op_threads)
      .def_property(
          "demos_per_object", [](const RuntimeConfig& c) { return c.demos_per_object; },
          [](RuntimeConfig& c, int n) {
            if (n < 0)
              throw py::value_error("RuntimeConfig.demos_per_object = " + std::to_string(n) +
                                    " (expected >= 0; 0 keeps every demonstration)");
            c.demos_per_object = n;
          },
          "The memory holds the first N demonstrations of each object, in the buffer's order "
          "(0: all; the protocol's default 1).");

  py::class_<PolicyRunConfig>(m, "PolicyRunConfig",
                              "A closed-loop policy's episode: max_steps (at the policy's dt), "
                              "SIGINT handling, the call guard.")
      .def(py::init<>())
      .def_readwrite("max_steps", &PolicyRunConfig::max_steps)
      .def_readwrite("handle_sigint", &PolicyRunConfig::handle_sigint)
      .def_readwrite("guard_calls", &PolicyRunConfig::guard_calls);

  py::class_<Policy, std::shared_ptr<Policy>>(
      m, "Policy",
      "A closed-loop policy (the baselines: BC, VINN, BC-GUAPO's last inch): the wrist "
      "observation to an end-effector twist and a gripper command, run by PolicyRunner or "
      "after a Runtime's alignment (Runtime.set_interaction_policy).")
      .def_property_readonly("name", &Policy::Name)
      .def_property_readonly("method", &Policy::Method)
      .def_property_readonly("dt", &Policy::Dt)
      .def_property_readonly("image_height", &Policy::ImageHeight)
      .def_property_readonly("image_width", &Policy::ImageWidth)
      .def(
          "act",
          [](Policy& p, const RgbdImage& observation) {
            PolicyAction a;
            {
              py::gil_scoped_release release;
              a = p.Act(observation);
            }
            py::dict out;
            out["twist"] = a.twist;
            out["gripper"] = a.gripper;
            out["demo"] = a.demo;
            out["step"] = a.step;
            out["similarity"] = a.similarity;
            return out;
          },
          py::arg("observation"),
          "The action for one observation of image_height x image_width (no safety checks: "
          "PolicyRunner applies them).")
      .def("reset", &Policy::Reset);

  m.def(
      "load_torch_policy",
      [](const std::filesystem::path& model_dir, int intra_op_threads) {
        py::gil_scoped_release release;
        return LoadTorchPolicy(model_dir, intra_op_threads);
      },
      py::arg("model_dir"), py::arg("intra_op_threads") = 0,
      "A TorchScript policy export (models/<name>/, manifest kind \"policy\": BC, BC-GUAPO's "
      "last inch). Errors name the manifest and field (e.g. an aligner given as a policy).");
  m.def(
      "load_vinn_policy",
      [](const std::filesystem::path& buffer, const std::filesystem::path& encoder_model, int k,
         double temperature, const IndexConfig& index, int intra_op_threads,
         int demos_per_object) -> std::shared_ptr<Policy> {
        py::gil_scoped_release release;
        return LoadVinnPolicy(buffer, encoder_model, VinnConfig{k, temperature}, index,
                              intra_op_threads, demos_per_object);
      },
      py::arg("buffer"), py::arg("encoder_model"), py::arg("k") = VinnConfig{}.k,
      py::arg("temperature") = VinnConfig{}.temperature, py::arg("index") = IndexConfig{},
      py::arg("intra_op_threads") = 0,
      py::arg("demos_per_object") = RuntimeConfig{}.demos_per_object,
      "VINN over the buffer's frame features of the encoder export's name and weights hash "
      "(rarbot extract-features), the first demos_per_object demos of each object (0: all).");

  py::class_<PolicyRunner>(m, "PolicyRunner",
                           "Runs a Policy closed loop on any rarbot._core.Robot under the "
                           "runtime's safety limits, call guard and interrupt handling.")
      .def(py::init([](std::shared_ptr<Policy> policy, const PolicyRunConfig& config,
                       const SafetyLimits& limits) {
             return std::make_unique<PolicyRunner>(std::move(policy), config, limits);
           }),
           py::arg("policy"), py::arg("config") = PolicyRunConfig{},
           py::arg("limits") = SafetyLimits{})
      .def(
          "run_episode",
          [](PolicyRunner& runner, Robot& robot, int episode) {
            EpisodeRecord record;
            {
              py::gil_scoped_release release;
              record = runner.RunEpisode(robot, episode);
            }
            return JsonToPython(ToJson(record));
          },
          py::arg("robot"), py::arg("episode") = 0,
          "One episode (GIL released); its record as a dict (the JSON-lines schema).")
      .def(
          "run_judged_episode",
          [](PolicyRunner& runner, Robot& robot, int episode, std::uint64_t seed,
             std::optional<double> settle_s) {
            {
              py::gil_scoped_release release;
              runner.SetSafetyLimits(LimitsForRobot(runner.safety(), robot.info()));
            }
            return JudgedEpisode([&runner](Robot& r, int e) { return runner.RunEpisode(r, e); },
                                 robot, episode, seed, settle_s);
          },
          py::arg("robot"), py::arg("episode") = 0, py::arg("seed") = 0,
          py::arg("settle_s") = std::nullopt,
          "One benchmark episode as Runtime.run_judged_episode: the workspace box from "
          "robot.info(), the scene reset from `seed` and the task's verdict in record['extra'] "
          "when the robot has episode control.")
      .def("set_safety_limits", &PolicyRunner::SetSafetyLimits, py::arg("limits"))
      .def_property_readonly(
          "policy", [](PolicyRunner& r) { return &r.policy(); },
          py::return_value_policy::reference_internal)
      .def_property_readonly("config", &PolicyRunner::config);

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
             const std::optional<std::filesystem::path>& encoder_model,
             const RuntimeConfig& config) {
            try {
              py::gil_scoped_release release;  // an approximate index over a large buffer
              return Runtime::Load({buffer, align_model, PathOrEmpty(encoder_model)}, config);
            } catch (const std::invalid_argument& e) {
              throw py::value_error(e.what());
            }
          },
          py::arg("buffer"), py::arg("align_model"), py::arg("encoder_model"),
          py::arg("config") = RuntimeConfig{},
          "Loads the memory buffer, the encoder and alignment TorchScript exports; checks they "
          "agree. encoder_model None: no retrieval and no memory, for an aligner whose manifest "
          "says goal_conditioned false (BC-GUAPO's) only.")
      .def(
          "run_episode",
          [](Runtime& rt, Robot& robot, int episode, const std::string& goal_demo) {
            EpisodeRecord record;
            {
              py::gil_scoped_release release;
              record = rt.RunEpisode(robot, episode, {goal_demo});
            }
            return JsonToPython(ToJson(record));
          },
          py::arg("robot"), py::arg("episode") = 0, py::arg("goal_demo") = "",
          "Runs one episode (GIL released) and returns its record as a dict (the JSON-lines "
          "schema). goal_demo: a demo's name (Runtime.demos) as the oracle goal, no retrieval; "
          "ValueError for a name the memory does not hold.")
      .def(
          "run_judged_episode",
          [](Runtime& rt, Robot& robot, int episode, std::uint64_t seed,
             std::optional<double> settle_s, const std::string& goal_demo) {
            EpisodeRecord record;
            {
              py::gil_scoped_release release;
              rt.SetSafetyLimits(LimitsForRobot(rt.config().safety, robot.info()));
              JudgedEpisodeOptions options;  // settle_s None: its default
              if (settle_s) options.settle_s = *settle_s;
              record = RunJudgedEpisode(rt, robot, episode, seed, options, {goal_demo});
            }
            return JsonToPython(ToJson(record));
          },
          py::arg("robot"), py::arg("episode") = 0, py::arg("seed") = 0,
          py::arg("settle_s") = std::nullopt, py::arg("goal_demo") = "",
          "One benchmark episode on any robot (GIL released): the workspace box from "
          "robot.info(); with episode control (a simulator) the scene reset from `seed`, "
          "settle_s of physics (None: JudgedEpisodeOptions' default) and the task's verdict in "
          "record['extra'] (task_success, task_progress, task_detail; goal: oracle, retrieved or "
          "none). goal_demo as run_episode's, checked before the reset.")
      .def(
          "set_interaction_policy",
          [](Runtime& rt, std::shared_ptr<Policy> policy, const PolicyRunConfig& config) {
            rt.SetInteractionPolicy(std::move(policy), config);
          },
          py::arg("policy"), py::arg("config") = PolicyRunConfig{},
          "BC-GUAPO's last inch: after the alignment, `policy` runs closed loop from the aligned "
          "pose for config.max_steps (the PolicyRunner's checks) instead of the replay; records "
          "method 'bc-guapo'. None: replay again.")
      .def_property_readonly("goal_conditioned",
                             [](Runtime& rt) { return rt.aligner().GoalConditioned(); })
      .def_property_readonly("has_encoder", &Runtime::has_encoder)
      .def_property_readonly(
          "demos",
          [](const Runtime& rt) {
            py::list out;
            for (const Demo& d : rt.memory().demos) {
              py::dict row;
              row["name"] = d.name;
              row["object"] = d.object_id;
              row["class"] = d.object_class;
              row["task"] = d.task;
              row["split"] = d.split;
              out.append(row);
            }
            return out;
          },
          "The memory's demos in its order: name, object, class, task, split (the oracle goal's "
          "candidates).")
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
      .def_property_readonly(
          "num_features",
          [](const Runtime& rt) { return rt.memory().index ? rt.memory().index->Size() : 0; })
      .def_property_readonly("index_kind",
                             [](const Runtime& rt) {
                               return rt.memory().index ? rt.memory().index->Kind()
                                                        : std::string("none");
                             })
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
  m.def("episode_seed", &EpisodeSeed, py::arg("base"), py::arg("index"),
        "The scene seed of a run's index-th episode, base + 1000003 index modulo 2^64 (the "
        "formula rarbot-deploy uses).");
  m.def("request_interrupt", &RequestInterrupt, "Asks running episodes to stop (as SIGINT does).");
  m.def("clear_interrupt", &ClearInterrupt);
  m.def("interrupt_requested", &InterruptRequested);
}

}  // namespace rarbot::bindings
