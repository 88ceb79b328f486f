// One benchmark episode on any robot: the scene reset from a seed when the robot has episode
// control (a simulator: in process, a plugin or behind the gRPC bridge), Algorithm 2, then the
// simulator's own task verdict. A real arm has no episode control: its episodes are judged by
// the runtime's outcome alone and a person resets the scene.
#pragma once

#include <cstdint>
#include <functional>

#include "rarbot/robot.h"
#include "rarbot/runtime/episode_record.h"
#include "rarbot/runtime/runtime.h"

namespace rarbot::runtime {

struct JudgedEpisodeOptions {
  double settle_s = 2.5;  // physics after a completed episode (a grasp needs its hold time)
  // Called before the episode's first command, after the scene's reset when the robot has
  // episode control (e.g. a video's first frame); not called when the reset fails.
  std::function<void()> after_reset;
};

// The runtime's safety limits with the workspace box of the driver (RobotInfo), when it has one.
SafetyLimits LimitsForRobot(const SafetyLimits& base, const RobotInfo& info);

// Runs one episode. With episode control, record.extra holds task_success, task_progress,
// task_detail, split and task, and record.object the simulator's object; a reset or verdict
// that fails (a remote simulator gone) ends the episode kRobotFailure, naming the call. Never
// throws for robot failures. `goal`: Runtime::RunEpisode's (an oracle goal is checked before the
// scene's reset: std::invalid_argument naming the demo and those the memory has).
EpisodeRecord RunJudgedEpisode(Runtime& runtime, Robot& robot, int episode, std::uint64_t seed,
                               const JudgedEpisodeOptions& options = {},
                               const EpisodeGoal& goal = {});

// The same for any episode runner (a baseline's PolicyRunner, policy.h): `run` performs the
// episode on the robot between the reset and the verdict; it must not throw for robot failures.
using EpisodeRunner = std::function<EpisodeRecord(Robot& robot, int episode)>;
EpisodeRecord RunJudgedEpisode(const EpisodeRunner& run, Robot& robot, int episode,
                               std::uint64_t seed, const JudgedEpisodeOptions& options = {});

// The scene seed of a run's `index`-th episode (counted over all objects): base + 1000003 index,
// modulo 2^64. One formula for rarbot-deploy, the Python protocol (rarbot.eval.protocol
// .episode_seed, bound as _core.episode_seed) and the experiments, so that the same base seed
// gives the same scenes whichever runs them. Runs whose base seeds differ by less than the stride
// never share a scene.
constexpr std::uint64_t EpisodeSeed(std::uint64_t base, std::uint64_t index) {
  return base + 1000003ULL * index;
}

// Whether the record's episode succeeded: the simulator's verdict when there is one, else the
// runtime's outcome (aligned and replayed).
bool EpisodeSucceeded(const EpisodeRecord& record);

}  // namespace rarbot::runtime
