// One runtime episode on the simulator, judged by the catalog's physical task predicate
// (rarbot/sim/tasks.h). Header-only so that the runtime library stays free of the simulator:
// used by rarbot-deploy and the Python bindings, which both link rarbot_sim.
#pragma once

#include <algorithm>

#include "rarbot/runtime/runtime.h"
#include "rarbot/sim/sim_robot.h"
#include "rarbot/sim/tasks.h"
#include "rarbot/sim/video.h"

namespace rarbot::runtime {

// Forwards to the simulated robot; after every motion command it updates the task monitor and
// appends a video frame (when recording).
class MonitoredSimRobot final : public Robot {
 public:
  MonitoredSimRobot(sim::SimRobot& robot, sim::TaskMonitor& monitor, sim::VideoRecorder* video)
      : robot_(robot), monitor_(monitor), video_(video) {}
  RgbdImage observe() override { return robot_.observe(); }
  Pose4 ee_pose() override { return robot_.ee_pose(); }
  MoveResult move_to(const Pose4& target) override { return After(robot_.move_to(target)); }
  MoveResult move_by(const Pose4& d) override { return After(robot_.move_by(d)); }
  MoveResult apply_twist(const Twist& t, double dt) override {
    return After(robot_.apply_twist(t, dt));
  }
  void set_gripper(double c) override { robot_.set_gripper(c); }
  void stop() override { robot_.stop(); }

 private:
  MoveResult After(MoveResult r) {
    monitor_.Update(robot_.world());
    if (video_) video_->Capture(robot_.world(), robot_.renderer());
    return r;
  }
  sim::SimRobot& robot_;
  sim::TaskMonitor& monitor_;
  sim::VideoRecorder* video_;
};

struct SimEpisodeOptions {
  double settle_s = 2.5;           // physics after a completed episode (grasp needs its hold time)
  double workspace_margin = 0.05;  // the runtime's workspace box: the world's, with this margin
};

// Runs one episode on `robot`, whose world was just Reset. Fills record.extra with task_success,
// task_progress, task_detail, split and task; returns the task status.
inline sim::TaskStatus RunSimEpisode(Runtime& runtime, sim::SimRobot& robot, int episode,
                                     EpisodeRecord& record, const SimEpisodeOptions& options = {},
                                     sim::VideoRecorder* video = nullptr) {
  sim::World& world = robot.world();
  SafetyLimits limits = runtime.config().safety;
  const auto box = world.Workspace(options.workspace_margin);
  limits.workspace_min = box.min();
  limits.workspace_max = box.max();
  runtime.SetSafetyLimits(limits);
  sim::TaskMonitor monitor(world);
  MonitoredSimRobot monitored(robot, monitor, video);
  record = runtime.RunEpisode(monitored, episode);
  if (record.outcome == Outcome::kSuccess) {
    const int per_update = std::max(1, static_cast<int>(0.05 / world.dt()));
    for (double t = 0; t < options.settle_s; t += per_update * world.dt()) {
      world.Step(per_update);
      monitor.Update(world);
      if (video) video->Capture(world, robot.renderer());
    }
  }
  monitor.Update(world);
  const sim::TaskStatus task = monitor.Status();
  record.object = world.object().name;
  record.extra["task_success"] = task.success;
  record.extra["task_progress"] = task.progress;
  record.extra["task_detail"] = task.detail;
  record.extra["split"] = world.object().split;
  record.extra["task"] = world.object().task;
  return task;
}

}  // namespace rarbot::runtime
