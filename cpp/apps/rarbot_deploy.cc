// rarbot-deploy: Algorithm 2 (Retrieve -> Align -> Replay) on a robot, C++ only (LibTorch runs
// the TorchScript exports; no Python at run time). The robot is the simulator in process
// (--robot sim: the paper's evaluation protocol on the simulated catalog, N episodes per
// object), an arm served by `rarbot robot serve` (--robot grpc://HOST:PORT) or a driver plugin
// (--robot plugin:PATH.so). A progress line per episode, a summary by split and task, a results
// JSON and the per-episode JSON-lines records.
#include <CLI/CLI.hpp>
#include <chrono>
#include <cstdio>
#include <filesystem>
#include <iostream>
#include <memory>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "deploy/policies.h"
#include "deploy/results.h"
#include "deploy/robots.h"
#include "rarbot/runtime/episode_record.h"
#include "rarbot/runtime/judged_episode.h"
#include "rarbot/runtime/runtime.h"
#include "rarbot/runtime/safety.h"

#if defined(RARBOT_HAS_sim)
#include "rarbot/sim/video.h"
#endif

namespace {

using namespace rarbot;
using namespace rarbot::runtime;

// The driver's camera model for the registration refinement; refuses --refine without one,
// naming the options that give it, instead of assuming the simulator's lens.
void CameraForRefinement(const RobotInfo& info, bool fovy_given, bool camera_xy_given,
                         RuntimeConfig& config) {
  if (!config.align.refine.enabled) return;
  if (info.camera) {
    if (!fovy_given) config.align.refine.fovy_deg = info.camera->FovyDeg();
    if (!camera_xy_given) {
      config.align.refine.camera_x_m = info.camera->offset_x_m;
      config.align.refine.camera_y_m = info.camera->offset_y_m;
    }
    return;
  }
  if (!fovy_given || !camera_xy_given)
    throw std::invalid_argument("--refine needs the wrist camera's model, and driver '" +
                                info.driver +
                                "' states none: pass --fovy and --camera-xy (or run without "
                                "--refine)");
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"rarbot-deploy: retrieval, alignment and replay on a robot (Algorithm 2)"};
  RuntimePaths paths;
  deploy::RobotOptions robot_options;
  std::string retrieve = "every";
  std::string out_path, records_path, video_dir;
  int episodes = 10, threads = 0;
  std::uint64_t seed = 0;
  RuntimeConfig config;
  double settle_s = 2.5;
  std::vector<double> workspace;
  app.add_option("--buffer", paths.buffer, "memory buffer directory")
      ->required()
      ->check(CLI::ExistingDirectory);
  app.add_option("--align-model", paths.alignment_model,
                 "alignment model directory (manifest.json + model.ts); --method rar only")
      ->check(CLI::ExistingDirectory);
  app.add_option("--encoder-model", paths.encoder_model,
                 "encoder model directory (manifest.json + model.ts); --method rar and vinn")
      ->check(CLI::ExistingDirectory);
  app.add_option("--robot", robot_options.url,
                 "robot: sim (the simulator in process), grpc://HOST:PORT (an arm served by "
                 "`rarbot robot serve`) or plugin:PATH.so (a driver library)");
  app.add_option("--robot-config", robot_options.robot_config,
                 "plugin:PATH.so: JSON file handed to the plugin's rarbot_robot_create")
      ->check(CLI::ExistingFile);
  app.add_option("--workspace", workspace,
                 "workspace box of the end-effector, world frame: xmin ymin zmin xmax ymax zmax "
                 "(m); required for a robot whose driver states none")
      ->expected(6);
  app.add_option("--objects", robot_options.objects,
                 "--robot sim: comma-separated object names or split:all|train|intra|inter");
  app.add_option("--max-objects", robot_options.max_objects,
                 "--robot sim: use only the first N selected objects (0: all)")
      ->check(CLI::NonNegativeNumber);
  app.add_option("--episodes", episodes, "episodes per object")->check(CLI::PositiveNumber);
  app.add_option("--seed", seed, "base seed of the object placements");
  app.add_option("--catalog-seed", robot_options.catalog_seed,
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
  CLI::Option* fovy_option =
      app.add_option("--fovy", config.align.refine.fovy_deg,
                     "refinement: the wrist camera's vertical field of view (degrees; default: "
                     "the driver's camera model)");
  std::vector<double> camera_xy{config.align.refine.camera_x_m, config.align.refine.camera_y_m};
  CLI::Option* camera_xy_option =
      app.add_option("--camera-xy", camera_xy,
                     "refinement: the wrist camera's optical centre in the end-effector's yaw "
                     "frame (x y, metres; default: the driver's camera model)")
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
  app.add_flag("--allow-demos-without-features", config.index.allow_demos_without_features,
               "leave the buffer's demos that lack the encoder's features out of retrieval "
               "(named in a warning) instead of refusing the buffer");
  app.add_option("--settle", settle_s,
                 "physics seconds after a completed episode before judging the task");
  app.add_option("--workspace-margin", robot_options.workspace_margin,
                 "--robot sim: workspace box margin around the table (m)");
  deploy::MethodOptions method;  // --method rar (default) or a baseline policy (deploy/policies.h)
  deploy::AddMethodOptions(app, method);
  CLI11_PARSE(app, argc, argv);
  config.align.refine.camera_x_m = camera_xy[0];
  config.align.refine.camera_y_m = camera_xy[1];
  config.align.retrieve_every_iteration = retrieve == "every";
  config.index.kind = IndexKindFromName(index_kind);

  try {
    config.intra_op_threads = threads;
    const std::vector<std::function<deploy::OpenedRobot()>> openers =
        deploy::RobotOpeners(robot_options);
    deploy::CheckMethodPaths(method, paths);
    // Exactly one of the two: the method's runtime, or a baseline's policy runner.
    std::unique_ptr<Runtime> runtime;
    std::unique_ptr<PolicyRunner> policy;
    if (method.method == "rar") {
      runtime = Runtime::Load(paths, config);
      std::printf(
          "rarbot-deploy: %zu demos, %d feature rows (encoder %s, index %s), alignment %s\n",
          runtime->memory().demos.size(), runtime->memory().index->Size(),
          runtime->encoder().EncoderName().c_str(), runtime->memory().index->Kind().c_str(),
          runtime->aligner().Name().c_str());
      if (const auto& missing = runtime->memory().demos_without_features; !missing.empty()) {
        std::string names;
        for (const std::string& n : missing) names += (names.empty() ? "" : ", ") + n;
        std::fprintf(stderr,
                     "rarbot-deploy: warning: %zu demos have no features of this encoder and are "
                     "left out of retrieval: %s\n",
                     missing.size(), names.c_str());
      }
      // The in-process simulator builds its scenes from the catalog of --catalog-seed.
      if (robot_options.url == "sim")
        CheckCatalogSeed(runtime->memory(), robot_options.catalog_seed);
    } else {
      policy = deploy::LoadPolicyRunner(method, paths, config);
      std::printf("rarbot-deploy: method %s, policy %s, %d steps per episode\n",
                  method.method.c_str(), policy->policy().Name().c_str(), method.policy.max_steps);
    }
    std::unique_ptr<EpisodeRecordWriter> writer;
    if (!records_path.empty()) writer = std::make_unique<EpisodeRecordWriter>(records_path);
#if defined(RARBOT_HAS_sim)
    const std::string video_ext = std::filesystem::path(video_dir).extension().string();
    const bool one_video = video_ext == ".mp4" || video_ext == ".avi";
    std::unique_ptr<sim::VideoRecorder> run_video;  // --video PATH.mp4: the whole run
    if (one_video) {
      run_video = std::make_unique<sim::VideoRecorder>(video_dir);
    } else if (!video_dir.empty()) {
      std::filesystem::create_directories(video_dir);
    }
#else
    if (!video_dir.empty())
      throw std::invalid_argument("--video: this rarbot-deploy was built without the simulator");
#endif
    InstallSigintHandler();  // SIGINT and SIGTERM: the arm stops now, the run ends after it

    deploy::Results results;
    std::string lost;  // why the run stopped early (a robot that can no longer be reached)
    int index = 0;
    const int total = episodes * static_cast<int>(openers.size());
    for (const auto& open : openers) {
      if (InterruptRequested() || !lost.empty()) break;
      deploy::OpenedRobot opened = open();
      Robot& robot = *opened.robot;
      const RobotInfo info = robot.info();
      // The workspace box: --workspace, else the driver's; a real arm without one is refused.
      SafetyLimits limits =
          LimitsForRobot(runtime ? runtime->config().safety : policy->safety(), info);
      if (!workspace.empty()) {
        limits.workspace_min = Vec3(workspace[0], workspace[1], workspace[2]);
        limits.workspace_max = Vec3(workspace[3], workspace[4], workspace[5]);
      } else if (!(info.workspace_min && info.workspace_max)) {
        throw std::invalid_argument("robot " + opened.label + " (driver '" + info.driver +
                                    "') states no workspace box: pass --workspace xmin ymin zmin "
                                    "xmax ymax zmax (metres, world frame)");
      }
      // Blocking alignment moves run at the driver's own speed: it must not exceed the runtime's.
      if (info.max_linear_speed > limits.max_linear_speed ||
          info.max_angular_speed > limits.max_angular_speed)
        throw std::invalid_argument(
            "robot " + opened.label + " moves at up to " + std::to_string(info.max_linear_speed) +
            " m/s, " + std::to_string(info.max_angular_speed) +
            " rad/s: above the runtime's limits (SafetyLimits.max_linear_speed " +
            std::to_string(limits.max_linear_speed) + " m/s, max_angular_speed " +
            std::to_string(limits.max_angular_speed) + " rad/s); lower the driver's speed");
      if (policy) {
        policy->SetSafetyLimits(limits);
      } else {
        runtime->SetSafetyLimits(limits);
        RuntimeConfig robot_config = runtime->config();
        CameraForRefinement(info, fovy_option->count() > 0, camera_xy_option->count() > 0,
                            robot_config);
        runtime->SetAlignConfig(robot_config.align);  // the refinement's camera: this driver's
      }
      robot.connect();
      for (int e = 0; e < episodes && !InterruptRequested(); ++e, ++index) {
        const std::uint64_t episode_seed = seed + 1000003ULL * static_cast<std::uint64_t>(index);
        JudgedEpisodeOptions episode_options;
        episode_options.settle_s = settle_s;
#if defined(RARBOT_HAS_sim)
        std::unique_ptr<sim::VideoRecorder> episode_video;
        if (!video_dir.empty() && !one_video && opened.sim)
          episode_video = std::make_unique<sim::VideoRecorder>(
              std::filesystem::path(video_dir) / (opened.label + "_" + std::to_string(e) + ".mp4"));
        sim::VideoRecorder* video = one_video ? run_video.get() : episode_video.get();
        struct ClearCallback {  // the callback refers to this episode's video
          sim::SimRobot* robot;
          ~ClearCallback() {
            if (robot) robot->SetStepCallback({}, 1);
          }
        } clear{video ? opened.sim : nullptr};
        if (video && opened.sim) {
          // Right after the episode's reset: its first frame, then one per video period.
          episode_options.after_reset = [video, &s = *opened.sim] {
            const int period = std::max(
                1, static_cast<int>(std::lround(1.0 / (sim::VideoConfig{}.fps * s.world().dt()))));
            video->Capture(s.world(), s.renderer());
            s.SetStepCallback([video, &s] { video->Capture(s.world(), s.renderer()); }, period);
          };
        }
#endif
        const auto t0 = std::chrono::steady_clock::now();
        EpisodeRecord record =
            runtime
                ? RunJudgedEpisode(*runtime, robot, index, episode_seed, episode_options)
                : RunJudgedEpisode([&policy](Robot& r, int e) { return policy->RunEpisode(r, e); },
                                   robot, index, episode_seed, episode_options);
        const double secs =
            std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
#if defined(RARBOT_HAS_sim)
        if (episode_video) episode_video->Close();
#endif
        if (record.object.empty()) record.object = opened.label;
        const bool success = EpisodeSucceeded(record);  // the simulator's predicate when judged
        results.Add(record, success, secs);
        if (writer) writer->Write(record);
        const std::string task_detail = record.extra.contains("task_detail")
                                            ? record.extra["task_detail"].get<std::string>()
                                            : std::string();
        std::printf(
            "[%d/%d] %-16s %-6s %-12s %s  retrieved %-16s sim %.3f  %2zu %s  %.1f s  %s  %s%s%s\n",
            index + 1, total, record.object.c_str(),
            record.extra.value("split", std::string("-")).c_str(),
            record.extra.value("task", std::string("-")).c_str(), success ? "SUCCESS" : "FAIL   ",
            record.demo_object.c_str(), record.similarity,
            policy ? record.policy_steps.size() : record.iterations.size(),
            policy ? "steps" : "its", secs, std::string(OutcomeName(record.outcome)).c_str(),
            task_detail.c_str(), record.detail.empty() ? "" : "; ", record.detail.c_str());
        std::fflush(stdout);
        if (lost = deploy::ConnectionError(robot); !lost.empty()) {
          std::fprintf(stderr, "rarbot-deploy: robot %s lost, run stopped: %s\n",
                       opened.label.c_str(), lost.c_str());
          ++index;
          break;
        }
      }
      robot.stop();
      try {
        robot.disconnect();
      } catch (const std::exception& e) {
        std::fprintf(stderr, "rarbot-deploy: disconnect from %s: %s\n", opened.label.c_str(),
                     e.what());
      }
    }
    results.PrintSummary();
#if defined(RARBOT_HAS_sim)
    if (run_video) {
      run_video->Close();
      std::printf("video: %s (%d frames)\n", video_dir.c_str(), run_video->frames());
    } else if (!video_dir.empty()) {
      std::printf("videos: %s/\n", video_dir.c_str());
    }
#endif
    if (!out_path.empty()) {
      deploy::WriteJsonAtomically(out_path,
                                  results.Document({{"format", "rarbot.results"},
                                                    {"method", method.method},
                                                    {"robot", robot_options.url},
                                                    {"buffer", paths.buffer.string()},
                                                    {"align_model", paths.alignment_model.string()},
                                                    {"encoder_model", paths.encoder_model.string()},
                                                    {"episodes_per_object", episodes},
                                                    {"seed", seed},
                                                    {"stopped", lost}}));
    }
    RestoreSigintHandler();
    if (!lost.empty()) return 3;
    return InterruptRequested() ? 130 : 0;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "rarbot-deploy: error: %s\n", e.what());
    return 2;
  }
}
