// rarbot-deploy's command line: every flag, parsed by CLI11 into one DeployOptions, with the
// flags that map onto runtime settings (--retrieve, --index, --camera-xy, --threads) already
// applied to its RuntimeConfig.
#pragma once

#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include "deploy/policies.h"
#include "deploy/robots.h"
#include "rarbot/runtime/runtime.h"

namespace rarbot::deploy {

struct DeployOptions {
  runtime::RuntimePaths paths;    // --buffer, --align-model, --encoder-model
  runtime::RuntimeConfig config;  // alignment, refinement, index and thread flags
  RobotOptions robot;             // --robot and the simulator's object selection
  MethodOptions method;           // --method and the baselines' flags
  std::string out_path;           // --out: results JSON (empty: none)
  std::string records_path;       // --records: episode records, JSON lines (empty: none)
  std::string video_dir;          // --video: PATH.mp4 (one video) or a directory (one per episode)
  int episodes = 10;              // per robot (per object for the simulator in process)
  std::uint64_t seed = 0;         // base seed of the scenes (runtime::EpisodeSeed)
  double settle_s = 2.5;          // physics after a completed episode, before the verdict
  std::vector<double> workspace;  // --workspace: 6 values, or empty (the driver's box)
  // Whether --fovy / --camera-xy were given: otherwise the refinement takes the driver's camera.
  bool fovy_given = false, camera_xy_given = false;
};

// Parses argv into `options`. Returns the exit status when the program should end now (--help:
// 0; a flag CLI11 refuses: its message printed and non-zero), std::nullopt to go on.
std::optional<int> ParseOptions(int argc, char** argv, DeployOptions& options);

}  // namespace rarbot::deploy
