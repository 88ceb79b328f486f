// One runtime episode on the simulator, judged by the catalog's physical task predicate
// (rarbot/sim/tasks.h). Header-only so that the runtime library stays free of the simulator:
// used by rarbot-deploy and the Python bindings, which both link rarbot_sim.
#pragma once

#include <algorithm>
#include <cmath>
#include <stdexcept>
#include <string>

#include "rarbot/runtime/runtime.h"
#include "rarbot/sim/sim_robot.h"
#include "rarbot/sim/tasks.h"
#include "rarbot/sim/video.h"

namespace rarbot::runtime {

// Forwards to the simulated robot; after every motion command it updates the task monitor.
class MonitoredSimRobot final : public Robot {
 public:
  MonitoredSimRobot(sim::SimRobot& robot, sim::TaskMonitor& monitor)
      : robot_(robot), monitor_(monitor) {}
  RgbdImage observe() override { return robot_.observe(); }
  Pose4 ee_pose() override { return robot_.ee_pose(); }
  MoveResult move_to(const Pose4& target) override { return After(robot_.move_to(target)); }
  MoveResult move_by(const Pose4& d) override { return After(robot_.move_by(d)); }
  MoveResult apply_twist(const Twist& t, double dt) override {
    return After(robot_.apply_twist(t, dt));
  }
  void set_gripper(double c) override { robot_.set_gripper(c); }
  void stop() override { robot_.stop(); }
  double now() override { return robot_.now(); }  // simulated time

 private:
  MoveResult After(MoveResult r) {
    monitor_.Update(robot_.world());
    return r;
  }
  sim::SimRobot& robot_;
  sim::TaskMonitor& monitor_;
};

struct SimEpisodeOptions {
  double settle_s = 2.5;           // physics after a completed episode (grasp needs its hold time)
  double workspace_margin = 0.05;  // the runtime's workspace box: the world's, with this margin
  double video_fps = 30.0;         // frames per second of SIMULATED time when recording
};

// Runs one episode on `robot`, whose world was just Reset. Fills record.extra with task_success,
// task_progress, task_detail, split and task; returns the task status. With `video`, a frame
// (wrist RGB | wrist depth | third-person) every 1 / video_fps s of simulated time, so the video
// plays at the speed of the simulated arm.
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
  MonitoredSimRobot monitored(robot, monitor);
  struct ClearCallback {  // the callback refers to this frame's video: removed on every exit
    sim::SimRobot& robot;
    ~ClearCallback() { robot.SetStepCallback({}, 1); }
  } clear{robot};
  if (video) {
    if (!(options.video_fps > 0))
      throw std::invalid_argument(
          "SimEpisodeOptions.video_fps = " + std::to_string(options.video_fps) + " (expected > 0)");
    const int period =
        std::max(1, static_cast<int>(std::lround(1.0 / (options.video_fps * world.dt()))));
    video->Capture(world, robot.renderer());  // the first frame: the start of the episode
    robot.SetStepCallback([video, &world, &robot] { video->Capture(world, robot.renderer()); },
                          period);
  }
  record = runtime.RunEpisode(monitored, episode);
  if (record.outcome == Outcome::kSuccess) {
    const int per_update = std::max(1, static_cast<int>(0.05 / world.dt()));
    for (double t = 0; t < options.settle_s; t += per_update * world.dt()) {
      robot.Wait(per_update * world.dt());  // physics, with the video callback
      monitor.Update(world);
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
