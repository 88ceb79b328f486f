#include "rarbot/runtime/judged_episode.h"

#include <exception>
#include <string>

namespace rarbot::runtime {

SafetyLimits LimitsForRobot(const SafetyLimits& base, const RobotInfo& info) {
  SafetyLimits limits = base;
  if (info.workspace_min && info.workspace_max) {
    limits.workspace_min = *info.workspace_min;
    limits.workspace_max = *info.workspace_max;
  }
  return limits;
}

EpisodeRecord RunJudgedEpisode(Runtime& runtime, Robot& robot, int episode, std::uint64_t seed,
                               const JudgedEpisodeOptions& options) {
  EpisodeControl* control = robot.episode_control();
  auto failed = [&](const char* call, const std::exception& e) {
    EpisodeRecord record;
    record.episode = episode;
    record.seed = seed;
    record.outcome = Outcome::kRobotFailure;
    record.detail = std::string(call) + " failed: " + e.what();
    try {
      robot.stop();
    } catch (...) {  // stop() must never throw; the episode already failed
    }
    return record;
  };
  if (control) {
    try {
      control->ResetEpisode(seed);
    } catch (const std::exception& e) {
      return failed("episode reset", e);
    }
  }
  EpisodeRecord record = runtime.RunEpisode(robot, episode);
  record.seed = seed;
  if (!control) return record;
  try {
    const TaskOutcome task =
        control->JudgeEpisode(record.outcome == Outcome::kSuccess, options.settle_s);
    record.object = task.object;
    record.extra["task_success"] = task.success;
    record.extra["task_progress"] = task.progress;
    record.extra["task_detail"] = task.detail;
    record.extra["split"] = task.split;
    record.extra["task"] = task.task;
  } catch (const std::exception& e) {
    EpisodeRecord lost = failed("task verdict", e);
    record.outcome = lost.outcome;
    record.detail = lost.detail;
  }
  return record;
}

bool EpisodeSucceeded(const EpisodeRecord& record) {
  if (record.extra.contains("task_success")) return record.extra["task_success"].get<bool>();
  return record.outcome == Outcome::kSuccess;
}

}  // namespace rarbot::runtime
