#include "deploy/options.h"

#include <CLI/CLI.hpp>

namespace rarbot::deploy {

std::optional<int> ParseOptions(int argc, char** argv, DeployOptions& o) {
  using runtime::IndexKindFromName;
  CLI::App app{"rarbot-deploy: retrieval, alignment and replay on a robot (Algorithm 2)"};
  runtime::RuntimeConfig& config = o.config;
  app.add_option("--buffer", o.paths.buffer, "memory buffer directory")
      ->required()
      ->check(CLI::ExistingDirectory);
  app.add_option("--align-model", o.paths.alignment_model,
                 "alignment model directory (manifest.json + model.ts); --method rar only")
      ->check(CLI::ExistingDirectory);
  app.add_option("--encoder-model", o.paths.encoder_model,
                 "encoder model directory (manifest.json + model.ts); --method rar and vinn")
      ->check(CLI::ExistingDirectory);
  app.add_option("--robot", o.robot.url,
                 "robot: sim (the simulator in process), grpc://HOST:PORT (an arm served by "
                 "`rarbot robot serve`) or plugin:PATH.so (a driver library)");
  app.add_option("--robot-config", o.robot.robot_config,
                 "plugin:PATH.so: JSON file handed to the plugin's rarbot_robot_create")
      ->check(CLI::ExistingFile);
  app.add_option("--workspace", o.workspace,
                 "workspace box of the end-effector, world frame: xmin ymin zmin xmax ymax zmax "
                 "(m); required for a robot whose driver states none")
      ->expected(6);
  app.add_option("--objects", o.robot.objects,
                 "--robot sim: comma-separated catalog names, split:all|train|intra|inter, user "
                 "spec .json files or directories of them (docs/objects.md)");
  app.add_option("--max-objects", o.robot.max_objects,
                 "--robot sim: use only the first N selected objects (0: all)")
      ->check(CLI::NonNegativeNumber);
  app.add_option("--episodes", o.episodes, "episodes per object")->check(CLI::PositiveNumber);
  app.add_option("--seed", o.seed, "base seed of the object placements");
  app.add_option("--catalog-seed", o.robot.catalog_seed,
                 "seed of the procedural catalog (must match the buffer's)");
  app.add_option("--video", o.video_dir,
                 "record [wrist RGB | wrist depth | third-person] at 30 fps of simulated time: "
                 "PATH.mp4 gets every episode in sequence, any other PATH is a directory with "
                 "one MP4 per episode");
  app.add_option("--out", o.out_path, "results JSON");
  app.add_option("--records", o.records_path, "episode records, JSON lines");
  std::string retrieve = "every";
  app.add_option("--retrieve", retrieve, "retrieve every iteration (Algorithm 2) or once")
      ->check(CLI::IsMember({"every", "once"}));
  app.add_option("--max-iterations", config.align.max_iterations,
                 "alignment iterations before giving up");
  app.add_option("--gain", config.align.gain, "fraction of each predicted displacement executed");
  app.add_option("--rotation-settle", config.align.rotation_settle_iterations,
                 "stop after this many iterations in a row within the translation threshold, "
                 "whatever the predicted rotation (0: both thresholds required)");
  app.add_option("--time-limit", config.align.time_limit_s, "alignment time limit (s)");
  std::string retrieval_state(runtime::StateFilterName(config.align.state.filter));
  app.add_option("--retrieval-state", retrieval_state,
                 "retrieve among the demonstrations that started in the robot's gripper state: "
                 "holding / empty (holding), also the fingers' width (holding-width), or all (off)")
      ->check(CLI::IsMember({"off", "holding", "holding-width"}));
  app.add_option("--state-width-tolerance", config.align.state.width_tolerance_m,
                 "--retrieval-state holding-width: finger width tolerance (m)");
  app.add_flag("--refine", config.align.refine.enabled,
               "after the network's stop, refine by registering the live view to the bottleneck "
               "image (ECC; the camera model of --fovy / --camera-xy)");
  app.add_flag("--follow-height,!--no-follow-height", config.align.height.enabled,
               "after the stop, move along z by the bottleneck view's object top minus the live "
               "view's (depth): the replay starts as far above the live object as the "
               "demonstration did above its own (default: on)");
  app.add_option("--follow-height-max", config.align.height.max_shift_m,
                 "--follow-height: the largest move (m)");
  CLI::Option* fovy = app.add_option("--fovy", config.align.refine.fovy_deg,
                                     "refinement: the wrist camera's vertical field of view "
                                     "(degrees; default: the driver's camera model)");
  std::vector<double> camera_xy{config.align.refine.camera_x_m, config.align.refine.camera_y_m};
  CLI::Option* camera_xy_option =
      app.add_option("--camera-xy", camera_xy,
                     "refinement: the wrist camera's optical centre in the end-effector's yaw "
                     "frame (x y, metres; default: the driver's camera model)")
          ->expected(2);
  app.add_option("--threads", config.intra_op_threads, "LibTorch intra-op threads (0: default)");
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
  app.add_option("--settle", o.settle_s,
                 "physics seconds after a completed episode before judging the task");
  app.add_option("--workspace-margin", o.robot.workspace_margin,
                 "--robot sim: workspace box margin around the table (m)");
  app.add_option("--query-deadline", o.robot.query_deadline_s,
                 "seconds a query (pose, clock, gripper) may take before the episode ends as a "
                 "watchdog stop (the gRPC client's deadline and the runtime's guard)");
  app.add_option("--observe-deadline", o.robot.observe_deadline_s,
                 "seconds an observation may take (gRPC and the runtime's guard)");
  app.add_option("--motion-deadline", o.robot.motion_deadline_s,
                 "seconds a blocking motion (move_to, move_by) may take (gRPC and the guard)");
  app.add_option("--twist-margin", o.robot.twist_margin_s,
                 "seconds a streamed twist may take beyond its dt (gRPC and the guard)");
  AddMethodOptions(app, o.method);  // --method rar (default) or a baseline policy (policies.h)
  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    return app.exit(e);
  }
  config.align.refine.camera_x_m = camera_xy[0];
  config.align.refine.camera_y_m = camera_xy[1];
  config.align.retrieve_every_iteration = retrieve == "every";
  config.index.kind = IndexKindFromName(index_kind);
  config.align.state.filter = runtime::StateFilterFromName(retrieval_state);
  config.deadlines.query_s = o.robot.query_deadline_s;
  config.deadlines.observe_s = o.robot.observe_deadline_s;
  config.deadlines.motion_s = o.robot.motion_deadline_s;
  config.deadlines.twist_margin_s = o.robot.twist_margin_s;
  o.fovy_given = fovy->count() > 0;
  o.camera_xy_given = camera_xy_option->count() > 0;
  return std::nullopt;
}

}  // namespace rarbot::deploy
