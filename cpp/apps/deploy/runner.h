// rarbot-deploy's episode runner: the method's Runtime (rar, bc-guapo) or a baseline's
// PolicyRunner (vinn, bc), loaded once for the run and fitted to each robot it drives (the
// driver's workspace box and speed, its camera model for the refinement).
#pragma once

#include <cstdint>
#include <memory>
#include <string>

#include "deploy/options.h"
#include "rarbot/robot.h"
#include "rarbot/runtime/episode_record.h"
#include "rarbot/runtime/judged_episode.h"
#include "rarbot/runtime/policy.h"
#include "rarbot/runtime/runtime.h"

namespace rarbot::deploy {

class Runner {
 public:
  // Loads the method's models and memory (checking the paths it needs first) and prints what
  // was loaded; with the simulator in process, refuses a memory from another catalog seed.
  static Runner Load(const DeployOptions& options);

  // Before the episodes on `robot` (opened as `label`): the safety limits of the run with the
  // workspace box of --workspace, else the driver's (refused when it states none), and for the
  // refinement the driver's camera model unless --fovy / --camera-xy gave one. Throws
  // std::invalid_argument naming the robot, the driver and the flag to pass.
  void ConfigureFor(const RobotInfo& info, const std::string& label, const DeployOptions& options);

  // One judged episode (judged_episode.h): the scene reset from `seed` when the robot has
  // episode control, the method, the verdict.
  runtime::EpisodeRecord RunEpisode(Robot& robot, int index, std::uint64_t seed,
                                    const runtime::JudgedEpisodeOptions& options);

 private:
  // Exactly one of the two is set.
  std::unique_ptr<runtime::Runtime> runtime_;
  std::unique_ptr<runtime::PolicyRunner> policy_;
};

}  // namespace rarbot::deploy
