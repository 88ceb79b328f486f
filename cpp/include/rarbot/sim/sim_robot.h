// SimRobot: the Robot interface (rarbot/robot.h) driven by the MuJoCo World. Motions move the
// gripper's mocap target and step physics (dt from the world, 0.002 s) until the gripper
// settles; observations come from the wrist camera through the Renderer.
//
// Threading: all calls on one thread, except stop(), which may be called from any thread and
// makes the motion in progress (move_to / apply_twist / set_gripper) end at its next physics
// step, holding the gripper where it is; move_to / apply_twist then return a "stopped"
// failure. stop() does not latch: the next command runs normally.
#pragma once

#include <atomic>
#include <functional>
#include <memory>
#include <mutex>

#include "rarbot/robot.h"
#include "rarbot/sim/renderer.h"
#include "rarbot/sim/tasks.h"
#include "rarbot/sim/world.h"

namespace rarbot::sim {

struct SimRobotConfig {
  double max_linear_speed = 0.25;     // m/s of the mocap target along the straight line
  double max_angular_speed = 1.5;     // rad/s about the yaw axis
  double position_tolerance = 0.003;  // m, reached when the gripper is this close
  double angle_tolerance = 0.02;      // rad
  double settle_timeout = 1.5;        // s allowed after the target stops moving
  double settle_speed = 0.01;         // m/s: gripper slower than this counts as settled
  double workspace_margin = 0.05;     // m around the table footprint (World::Workspace)
  // set_gripper steps physics until the fingers stop (a closing grasp is done when it returns)
  // for at most this long; 0 makes it non-blocking (streamed replay sets the command and the
  // following apply_twist calls step the physics).
  double gripper_timeout = 1.0;        // s
  double gripper_settle_speed = 2e-3;  // m/s of the finger joints
};

// Also the simulator's EpisodeControl: ResetEpisode places the object from a seed and starts a
// TaskMonitor, which every motion command then updates; JudgeEpisode lets physics settle and
// returns the catalog's task predicate. The same object serves in process, as the reference
// plugin and behind the gRPC bridge, so the three are judged by one predicate.
//
// Also teach mode (TeachControl): while it is on, motion commands are refused and the arm
// follows a "hand" instead, HandStep's pose stream (a test or script playing the person, e.g.
// ScriptedHand in demonstrator.h), so that kinesthetic teaching is exercised exactly as on a
// real arm. observe, ee_pose, ReadTeach and HandStep may be called from different threads.
class SimRobot : public Robot, public EpisodeControl, public TeachControl {
 public:
  SimRobot(std::shared_ptr<World> world, std::shared_ptr<Renderer> renderer,
           SimRobotConfig config = {});
  // Convenience: a renderer on the calling thread's default back-end.
  explicit SimRobot(std::shared_ptr<World> world, SimRobotConfig config = {});

  RgbdImage observe() override;
  Pose4 ee_pose() override;
  MoveResult move_to(const Pose4& target_world) override;
  MoveResult apply_twist(const Twist& twist_ee, double dt) override;
  void set_gripper(double command) override;
  // Holding: fingers commanded closed and held apart by something (wider than
  // kHoldingMinWidthM); the width is the pads' distance.
  GripperState gripper_state() override;
  static constexpr double kHoldingMinWidthM = 0.003;
  void stop() override;
  // Simulated time (World::time()): the runtime's watchdog and time limits then measure the
  // simulation, not how fast this machine runs it.
  double now() override;
  // driver "sim": the wrist camera's size and pinhole model, the workspace box (the table's
  // with config.workspace_margin), the speed limits, capabilities gripper + episode_control.
  RobotInfo info() override;
  EpisodeControl* episode_control() override { return this; }
  TeachControl* teach_control() override { return this; }
  void SetTeachMode(bool on) override;
  bool TeachMode() override { return teach_mode_.load(); }
  TeachSample ReadTeach() override;
  // The hand, in teach mode only: moves the arm to `target` (world T_WE) over dt seconds of
  // physics, the gripper command set to `gripper`; fails outside teach mode or the workspace.
  MoveResult HandStep(const SE3& target, double gripper, double dt);
  void ResetEpisode(std::uint64_t seed) override;
  TaskOutcome JudgeEpisode(bool settle, double settle_s) override;

  // Calls `callback` every `period_steps` physics steps that a command of this robot takes
  // (e.g. to record a video at a frame rate: period = 1 / (fps * dt)); an empty callback
  // removes it. The callback runs on the calling thread, inside the command.
  void SetStepCallback(std::function<void()> callback, int period_steps);

  // Steps physics for `seconds` with the current targets (the step callback runs).
  void Wait(double seconds);

  // Full-SE(3) version of move_to (used by scripted demonstrations that tilt the gripper).
  MoveResult MoveToSE3(const SE3& target_T_WE);

  World& world() { return *world_; }
  Renderer& renderer() { return *renderer_; }
  std::shared_ptr<World> world_ptr() const { return world_; }
  std::shared_ptr<Renderer> renderer_ptr() const { return renderer_; }
  const SimRobotConfig& config() const { return config_; }
  // Seconds of simulated time spent by the last motion command.
  double last_motion_time() const { return last_motion_time_; }

 private:
  bool InWorkspace(const Vec3& p) const;
  MoveResult WaitSettled(const SE3& target, double timeout, unsigned generation);
  void Hold();
  void Step();  // one physics step, plus the step callback when due
  void Monitor();
  MoveResult StepTwist(const Twist& twist_ee,
                       double dt);  // apply_twist without the monitor  // the task monitor's update
                                    // after a command, when an episode runs

  std::shared_ptr<World> world_;
  std::shared_ptr<Renderer> renderer_;
  SimRobotConfig config_;
  std::atomic<unsigned> stop_generation_{0};
  double last_motion_time_ = 0;
  std::function<void()> step_callback_;
  int callback_period_ = 1;
  long long steps_ = 0;
  std::unique_ptr<TaskMonitor> monitor_;  // from ResetEpisode on
  std::atomic<bool> teach_mode_{false};
  std::mutex mutex_;  // the world, between the hand's thread and the reader's
};

}  // namespace rarbot::sim
