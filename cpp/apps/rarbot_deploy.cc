// rarbot-deploy: Algorithm 2 (Retrieve -> Align -> Replay) on a robot, C++ only (LibTorch runs
// the TorchScript exports; no Python at run time). With --robot sim it runs the paper's
// evaluation protocol on the simulated catalog: N episodes per object, a progress line per
// episode, a summary by split and task, a results JSON and the per-episode JSON-lines records.
#include <CLI/CLI.hpp>
#include <chrono>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <map>
#include <memory>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "rarbot/runtime/episode_record.h"
#include "rarbot/runtime/runtime.h"
#include "rarbot/runtime/safety.h"
#include "rarbot/runtime/sim_episode.h"
#include "rarbot/sim/catalog.h"
#include "rarbot/sim/renderer.h"
#include "rarbot/sim/sim_robot.h"
#include "rarbot/sim/tasks.h"
#include "rarbot/sim/video.h"
#include "rarbot/sim/world.h"

namespace {

using namespace rarbot;
using namespace rarbot::runtime;

std::vector<sim::ObjectSpec> SelectObjects(const sim::Catalog& catalog,
                                           const std::string& selection) {
  std::vector<sim::ObjectSpec> out;
  std::stringstream ss(selection);
  std::string item;
  while (std::getline(ss, item, ',')) {
    if (item.empty()) continue;
    if (item.rfind("split:", 0) == 0) {
      const std::string split = item.substr(6);
      if (split == "all") {
        for (const auto& o : catalog.objects()) out.push_back(o);
      } else {
        sim::CheckSplit(split);
        for (const auto& o : catalog.Split(split)) out.push_back(o);
      }
    } else {
      if (!catalog.Contains(item)) {
        std::string names;
        for (const auto& n : catalog.Names()) names += (names.empty() ? "" : ", ") + n;
        throw std::invalid_argument("--objects: unknown object '" + item +
                                    "' (expected one of: " + names + ")");
      }
      out.push_back(catalog.Get(item));
    }
  }
  if (out.empty()) throw std::invalid_argument("--objects '" + selection + "' selects no object");
  return out;
}

struct Tally {
  int episodes = 0, success = 0;
  void Add(bool ok) { ++episodes, success += ok; }
  double Rate() const { return episodes ? double(success) / episodes : 0.0; }
};

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"rarbot-deploy: retrieval, alignment and replay on a robot (Algorithm 2)"};
  RuntimePaths paths;
  std::string robot_kind = "sim", objects = "split:all", retrieve = "every";
  std::string out_path, records_path, video_dir;
  int episodes = 10, threads = 0, max_objects = 0;
  std::uint64_t seed = 0, catalog_seed = 0;
  RuntimeConfig config;
  double workspace_margin = 0.05, settle_s = 2.5;
  app.add_option("--buffer", paths.buffer, "memory buffer directory")
      ->required()
      ->check(CLI::ExistingDirectory);
  app.add_option("--align-model", paths.alignment_model,
                 "alignment model directory (manifest.json + model.ts)")
      ->required()
      ->check(CLI::ExistingDirectory);
  app.add_option("--encoder-model", paths.encoder_model,
                 "encoder model directory (manifest.json + model.ts)")
      ->required()
      ->check(CLI::ExistingDirectory);
  app.add_option("--robot", robot_kind, "robot driver")->check(CLI::IsMember({"sim"}));
  app.add_option("--objects", objects,
                 "comma-separated object names or split:all|train|intra|inter");
  app.add_option("--max-objects", max_objects, "use only the first N selected objects (0: all)")
      ->check(CLI::NonNegativeNumber);
  app.add_option("--episodes", episodes, "episodes per object")->check(CLI::PositiveNumber);
  app.add_option("--seed", seed, "base seed of the object placements");
  app.add_option("--catalog-seed", catalog_seed,
                 "seed of the procedural catalog (must match the buffer's)");
  app.add_option("--video", video_dir,
                 "record [wrist RGB | wrist depth | third-person] at 30 fps of simulated time: "
                 "PATH.mp4 gets every episode in sequence, any other PATH is a directory with "
                 "one MP4 per episode");
  app.add_option("--out", out_path, "results JSON");
  app.add_option("--records", records_path, "episode records, JSON lines");
  app.add_option("--retrieve", retrieve, "retrieve every iteration (Algorithm 2) or once")
      ->check(CLI::IsMember({"every", "once"}));
  app.add_option("--max-iterations", config.align.max_iterations,
                 "alignment iterations before giving up");
  app.add_option("--gain", config.align.gain, "fraction of each predicted displacement executed");
  app.add_option("--rotation-settle", config.align.rotation_settle_iterations,
                 "stop after this many iterations in a row within the translation threshold, "
                 "whatever the predicted rotation (0: both thresholds required)");
  app.add_option("--time-limit", config.align.time_limit_s, "alignment time limit (s)");
  app.add_flag("--refine", config.align.refine.enabled,
               "after the network's stop, refine by registering the live view to the bottleneck "
               "image (ECC; the camera model of --fovy / --camera-xy)");
  app.add_option("--fovy", config.align.refine.fovy_deg,
                 "refinement: the wrist camera's vertical field of view (degrees)");
  std::vector<double> camera_xy{config.align.refine.camera_x_m, config.align.refine.camera_y_m};
  app.add_option("--camera-xy", camera_xy,
                 "refinement: the wrist camera's optical centre in the end-effector's yaw frame "
                 "(x y, metres)")
      ->expected(2);
  app.add_option("--threads", threads, "LibTorch intra-op threads (0: default)");
  std::string index_kind = "exact";
  app.add_option(
         "--index", index_kind,
         "retrieval index: exact (cosine scan) or approximate FAISS (faiss-hnsw, faiss-ivf)")
      ->check(CLI::IsMember({"exact", "faiss-hnsw", "faiss-ivf"}));
  app.add_option("--ef-search", config.index.faiss.hnsw_ef_search,
                 "faiss-hnsw: query beam width (recall vs time)");
  app.add_option("--nprobe", config.index.faiss.ivf_nprobe,
                 "faiss-ivf: inverted lists visited per query");
  app.add_option("--settle", settle_s,
                 "physics seconds after a completed episode before judging the task");
  app.add_option("--workspace-margin", workspace_margin,
                 "workspace box margin around the table (m)");
  CLI11_PARSE(app, argc, argv);
  config.align.refine.camera_x_m = camera_xy[0];
  config.align.refine.camera_y_m = camera_xy[1];
  config.align.retrieve_every_iteration = retrieve == "every";
  config.index.kind = IndexKindFromName(index_kind);

  try {
    config.intra_op_threads = threads;
    std::unique_ptr<Runtime> runtime = Runtime::Load(paths, config);
    std::printf("rarbot-deploy: %zu demos, %d feature rows (encoder %s, index %s), alignment %s\n",
                runtime->memory().demos.size(), runtime->memory().index->Size(),
                runtime->encoder().EncoderName().c_str(), runtime->memory().index->Kind().c_str(),
                runtime->aligner().Name().c_str());
    const sim::Catalog catalog = sim::Catalog::Procedural(catalog_seed);
    std::vector<sim::ObjectSpec> selected = SelectObjects(catalog, objects);
    if (max_objects > 0 && static_cast<int>(selected.size()) > max_objects)
      selected.resize(static_cast<std::size_t>(max_objects));
    std::unique_ptr<EpisodeRecordWriter> writer;
    if (!records_path.empty()) writer = std::make_unique<EpisodeRecordWriter>(records_path);
    const std::string video_ext = std::filesystem::path(video_dir).extension().string();
    const bool one_video = video_ext == ".mp4" || video_ext == ".avi";
    std::unique_ptr<sim::VideoRecorder> run_video;  // --video PATH.mp4: the whole run
    if (one_video) {
      run_video = std::make_unique<sim::VideoRecorder>(video_dir);
    } else if (!video_dir.empty()) {
      std::filesystem::create_directories(video_dir);
    }
    InstallSigintHandler();

    std::map<std::string, Tally> by_split, by_task, by_object;
    std::map<std::string, std::string> object_split, object_task;
    std::map<std::string, int> reasons;
    nlohmann::json results = nlohmann::json::array();
    int index = 0;
    const int total = episodes * static_cast<int>(selected.size());
    for (const sim::ObjectSpec& spec : selected) {
      if (InterruptRequested()) break;
      auto world = std::make_shared<sim::World>(spec);
      auto renderer = std::make_shared<sim::Renderer>(*world);
      sim::SimRobot sim_robot(world, renderer);
      object_split[spec.name] = spec.split;
      object_task[spec.name] = spec.task;
      for (int e = 0; e < episodes && !InterruptRequested(); ++e, ++index) {
        const std::uint64_t episode_seed = seed + 1000003ULL * static_cast<std::uint64_t>(index);
        world->Reset(episode_seed);
        std::unique_ptr<sim::VideoRecorder> episode_video;
        if (!video_dir.empty() && !one_video)
          episode_video = std::make_unique<sim::VideoRecorder>(
              std::filesystem::path(video_dir) / (spec.name + "_" + std::to_string(e) + ".mp4"));
        sim::VideoRecorder* video = one_video ? run_video.get() : episode_video.get();
        const auto t0 = std::chrono::steady_clock::now();
        EpisodeRecord record;
        SimEpisodeOptions sim_options;
        sim_options.settle_s = settle_s;
        sim_options.workspace_margin = workspace_margin;
        const sim::TaskStatus task =
            RunSimEpisode(*runtime, sim_robot, index, record, sim_options, video);
        const double secs =
            std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
        if (episode_video) episode_video->Close();
        record.object = spec.name;
        record.seed = episode_seed;
        const bool success = task.success;  // the catalog's physical predicate decides
        by_split[spec.split].Add(success);
        by_task[spec.task].Add(success);
        by_object[spec.name].Add(success);
        ++reasons[std::string(OutcomeName(record.outcome))];
        if (writer) writer->Write(record);
        results.push_back({{"episode", index},
                           {"object", spec.name},
                           {"split", spec.split},
                           {"task", spec.task},
                           {"seed", episode_seed},
                           {"success", success},
                           {"outcome", OutcomeName(record.outcome)},
                           {"reason", record.detail},
                           {"task_detail", task.detail},
                           {"retrieved", record.demo_object},
                           {"similarity", record.similarity},
                           {"iterations", record.iterations.size()},
                           {"seconds", secs}});
        std::printf(
            "[%d/%d] %-16s %-6s %-12s %s  retrieved %-16s sim %.3f  %2zu its  %.1f s  %s  %s%s%s\n",
            index + 1, total, spec.name.c_str(), spec.split.c_str(), spec.task.c_str(),
            success ? "SUCCESS" : "FAIL   ", record.demo_object.c_str(), record.similarity,
            record.iterations.size(), secs, std::string(OutcomeName(record.outcome)).c_str(),
            task.detail.c_str(), record.detail.empty() ? "" : "; ", record.detail.c_str());
        std::fflush(stdout);
      }
    }
    std::printf("\n%-12s %-14s %8s %8s\n", "group", "name", "episodes", "success");
    for (const auto& [name, t] : by_split)
      std::printf("%-12s %-14s %8d %7.1f%%\n", "split", name.c_str(), t.episodes, 100 * t.Rate());
    for (const auto& [name, t] : by_task)
      std::printf("%-12s %-14s %8d %7.1f%%\n", "task", name.c_str(), t.episodes, 100 * t.Rate());
    std::printf("outcomes:");
    for (const auto& [name, n] : reasons) std::printf(" %s=%d", name.c_str(), n);
    std::printf("\n");
    if (run_video) {
      run_video->Close();
      std::printf("video: %s (%d frames)\n", video_dir.c_str(), run_video->frames());
    } else if (!video_dir.empty()) {
      std::printf("videos: %s/\n", video_dir.c_str());
    }
    if (!out_path.empty()) {
      nlohmann::json summary = {{"by_split", nlohmann::json::object()},
                                {"by_task", nlohmann::json::object()},
                                {"by_object", nlohmann::json::object()},
                                {"outcomes", reasons}};
      for (const auto& [n, t] : by_split)
        summary["by_split"][n] = {
            {"episodes", t.episodes}, {"success", t.success}, {"rate", t.Rate()}};
      for (const auto& [n, t] : by_task)
        summary["by_task"][n] = {
            {"episodes", t.episodes}, {"success", t.success}, {"rate", t.Rate()}};
      for (const auto& [n, t] : by_object)
        summary["by_object"][n] = {{"episodes", t.episodes},
                                   {"success", t.success},
                                   {"rate", t.Rate()},
                                   {"split", object_split[n]},
                                   {"task", object_task[n]}};
      const nlohmann::json doc = {{"format", "rarbot.results"},
                                  {"method", "rar"},
                                  {"buffer", paths.buffer.string()},
                                  {"align_model", paths.alignment_model.string()},
                                  {"encoder_model", paths.encoder_model.string()},
                                  {"episodes_per_object", episodes},
                                  {"seed", seed},
                                  {"summary", summary},
                                  {"episodes", results}};
      std::ofstream(out_path) << doc.dump(2) << "\n";
    }
    RestoreSigintHandler();
    return InterruptRequested() ? 130 : 0;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "rarbot-deploy: error: %s\n", e.what());
    return 2;
  }
}
