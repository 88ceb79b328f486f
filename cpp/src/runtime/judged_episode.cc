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
                               const JudgedEpisodeOptions& options, const EpisodeGoal& goal) {
  runtime.CheckEpisode(goal);  // an unknown demo is refused before the scene is reset
  return RunJudgedEpisode(
      [&runtime, &goal](Robot& r, int e) { return runtime.RunEpisode(r, e, goal); }, robot, episode,
      seed, options);
}

EpisodeRecord RunJudgedEpisode(const EpisodeRunner& run, Robot& robot, int episode,
                               std::uint64_t seed, const JudgedEpisodeOptions& options) {
  EpisodeControl* control = robot.episode_control();
  // A reset or verdict that throws (a remote simulator gone): the episode failed, the arm stops.
  auto fail = [&robot](EpisodeRecord& record, const char* call, const std::exception& e) {
    record.outcome = Outcome::kRobotFailure;
    record.detail = std::string(call) + " failed: " + e.what();
    try {
      robot.stop();
    } catch (...) {  // stop() must never throw; the episode already failed
    }
  };
  if (control) {
    try {
      control->ResetEpisode(seed);
    } catch (const std::exception& e) {
      EpisodeRecord record;
      record.episode = episode;
      record.seed = seed;
      fail(record, "episode reset", e);
      return record;
    }
  }
  if (options.after_reset) options.after_reset();
  EpisodeRecord record = run(robot, episode);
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
    fail(record, "task verdict", e);
  }
  return record;
}

bool EpisodeSucceeded(const EpisodeRecord& record) {
  if (record.extra.contains("task_success")) return record.extra["task_success"].get<bool>();
  return record.outcome == Outcome::kSuccess;
}

}  // namespace rarbot::runtime
