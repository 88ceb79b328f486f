// Python bindings of the simulator's content half: task predicates, the scripted
// demonstrator (replay measurement), Algorithm-1 collection into a buffer and the views of the
// catalog contact sheet. Included by bindings/sim.cc, which calls BindSimContent(m) after
// binding ObjectSpec / Catalog / World (the types used here).
#pragma once

#include <pybind11/numpy.h>
#include <pybind11/pybind11.h>
#include <pybind11/stl.h>
#include <pybind11/stl/filesystem.h>

#include <memory>
#include <string>
#include <vector>

#include "rarbot/sim/catalog.h"
#include "rarbot/sim/collection.h"
#include "rarbot/sim/demonstrator.h"
#include "rarbot/sim/renderer.h"
#include "rarbot/sim/tasks.h"

namespace rarbot::bindings {

namespace sim_content_detail {

inline pybind11::array_t<std::uint8_t> RgbArray(const RgbdImage& image) {
  pybind11::array_t<std::uint8_t> out(
      {pybind11::ssize_t{image.height}, pybind11::ssize_t{image.width}, pybind11::ssize_t{3}});
  std::copy(image.rgb.begin(), image.rgb.end(), out.mutable_data());
  return out;
}

// Records the expert demonstration at placement seed `demo_seed`, then replays it open-loop
// from b^W for `poses` new placements. Returns a dict of results.
inline pybind11::dict MeasureReplay(const sim::ObjectSpec& spec, int poses, std::uint64_t demo_seed,
                                    std::uint64_t first_seed) {
  if (poses < 0) throw pybind11::value_error("measure_replay: poses must be >= 0");
  bool demo_ok = false;
  std::string demo_detail;
  std::vector<bool> ok;
  std::vector<std::string> details;
  {
    pybind11::gil_scoped_release release;
    auto world = std::make_shared<sim::World>(spec);
    world->Reset(demo_seed);
    sim::SimRobotConfig rc;
    rc.gripper_timeout = 0;
    sim::SimRobot robot(world, rc);
    const sim::RecordedDemo d = sim::RecordDemonstration(robot);
    demo_ok = d.result.status.success && d.result.motion.ok;
    demo_detail =
        d.result.status.detail + (d.result.motion.ok ? "" : " | " + d.result.motion.reason);
    for (int i = 0; i < poses; ++i) {
      world->Reset(first_seed + static_cast<std::uint64_t>(i));
      const sim::EpisodeResult r = sim::ReplayFromBottleneck(robot, d.trajectory);
      ok.push_back(r.status.success && r.motion.ok);
      details.push_back(r.status.detail + (r.motion.ok ? "" : " | " + r.motion.reason));
    }
  }
  pybind11::dict out;
  out["demo_success"] = demo_ok;
  out["demo_detail"] = demo_detail;
  out["success"] = ok;
  out["detail"] = details;
  return out;
}

// Wrist view from b^W and the third-person view, after a reset with `seed`.
inline pybind11::tuple ObjectViews(const sim::ObjectSpec& spec, std::uint64_t seed) {
  RgbdImage wrist, third;
  {
    pybind11::gil_scoped_release release;
    auto world = std::make_shared<sim::World>(spec);
    world->Reset(seed);
    sim::Renderer renderer(*world);
    third = renderer.RenderThirdPerson(*world);
    world->TeleportGripper(EndEffectorToSE3(sim::BottleneckInWorld(*world)));
    // The held object travels with the gripper for the picture.
    wrist = renderer.RenderWrist(*world);
  }
  return pybind11::make_tuple(RgbArray(wrist), RgbArray(third));
}

}  // namespace sim_content_detail

inline void BindSimContent(pybind11::module_& m) {
  namespace py = pybind11;
  m.def("sim_training_classes", &sim::TrainingClasses, "Object classes demonstrated in training.");
  m.def("sim_unseen_classes", &sim::UnseenClasses,
        "Object classes only seen at test time (inter split).");
  m.def(
      "sim_bottleneck_in_world", [](const sim::World& w) { return sim::BottleneckInWorld(w); },
      py::arg("world"), "b^W for the world's current object pose.");
  m.def("sim_measure_replay", &sim_content_detail::MeasureReplay, py::arg("spec"),
        py::arg("poses") = 10, py::arg("demo_seed") = 0, py::arg("first_seed") = 1000,
        "Records the scripted demonstration, replays it open-loop from b^W for `poses` new object "
        "poses; "
        "returns {demo_success, demo_detail, success: [bool], detail: [str]}.");
  m.def("sim_object_views", &sim_content_detail::ObjectViews, py::arg("spec"), py::arg("seed") = 0,
        "(wrist RGB at the bottleneck, third-person RGB) uint8 arrays for the catalog contact "
        "sheet.");
  m.def(
      "sim_collect_object_to_buffer",
      [](const sim::ObjectSpec& spec, const std::filesystem::path& buffer_dir, int observations,
         std::uint64_t seed, py::object progress, bool frames, int placement, bool approach) {
        if (observations < 1)
          throw py::value_error("observations: expected >= 1, got " + std::to_string(observations));
        if (placement < 0)
          throw py::value_error("placement: expected >= 0, got " + std::to_string(placement));
        sim::CollectionConfig cfg;
        cfg.observations = observations;
        cfg.seed = seed;
        cfg.record_frames = frames;
        cfg.record_approach = approach;
        cfg.placement = placement;
        std::vector<std::string> names;
        double seconds = 0, demo_seconds = 0, approach_seconds = 0;
        std::size_t approach_steps = 0;
        bool success = false;
        std::string detail;
        {
          py::gil_scoped_release release;
          const sim::CollectionResult r = sim::CollectObject(spec, cfg, [&](int done, int total) {
            if (progress.is_none()) return;
            py::gil_scoped_acquire acquire;
            progress(done, total);
          });
          seconds = r.collect_seconds;
          demo_seconds = r.demo_seconds;
          approach_seconds = r.approach_seconds;
          approach_steps = r.demo.num_approach_steps();
          success = r.status.success;
          detail = r.status.detail;
          MemoryBuffer buffer = std::filesystem::exists(buffer_dir / "manifest.json")
                                    ? MemoryBuffer::Open(buffer_dir)
                                    : MemoryBuffer::Create(buffer_dir);
          names.push_back(buffer.Append(r.demo));
        }
        py::dict out;
        out["demo"] = names.front();
        out["collect_seconds"] = seconds;
        out["demo_seconds"] = demo_seconds;
        out["approach_seconds"] = approach_seconds;
        out["approach_steps"] = approach_steps;
        out["seed"] = sim::PlacementSeed(seed, placement);
        out["demo_success"] = success;
        out["demo_detail"] = detail;
        return out;
      },
      py::arg("spec"), py::arg("buffer_dir"), py::arg("observations") = 1000, py::arg("seed") = 0,
      py::arg("progress") = py::none(), py::arg("frames") = true, py::arg("placement") = 0,
      py::arg("approach") = true,
      "Algorithm 1 for one object: I labelled observations around b^W plus the scripted "
      "demonstration (with frames: the wrist observation before each step; with approach too: "
      "the approach from the episode's start pose to b^W), at placement `placement` of `seed` "
      "(0: the reset with seed itself; sim::PlacementSeed), appended to the buffer (created when "
      "missing). progress(done, total) is called every 50 observations. Returns {demo, "
      "collect_seconds, demo_seconds, approach_seconds, approach_steps, seed, demo_success, "
      "demo_detail}.");
}

}  // namespace rarbot::bindings
