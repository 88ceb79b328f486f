// The demonstrator: a scripted expert standing in for kinesthetic teaching. For every catalog
// object it knows b^O (ObjectSpec::bottleneck_in_object); starting at b^W it performs the task
// and records exactly what a human demonstration gives: end-effector-frame twists and gripper
// commands at 20 Hz. Twists are derived from successive commanded poses with LogSE3, so an
// open-loop replay through Robot::apply_twist from b^W reproduces the motion relative to b^W.
#pragma once

#include <string>
#include <vector>

#include "rarbot/robot.h"
#include "rarbot/sim/sim_robot.h"
#include "rarbot/sim/tasks.h"
#include "rarbot/sim/world.h"

namespace rarbot::sim {

struct Trajectory {
  std::vector<Twist> twist;     // end-effector frame, constant over each step
  std::vector<double> gripper;  // command in [0, 1] during each step
  double dt = 0.05;             // 20 Hz
  std::size_t size() const { return twist.size(); }
};

// One segment of the expert's plan: go to `pose` (world SE(3) end-effector pose) in `duration`
// seconds with the gripper at `gripper`.
struct Waypoint {
  SE3 pose;
  double gripper = 0;
  double duration = 1.0;
};

// Perturbations of the expert (for near-miss tests): an offset of every approach pose in the
// object frame, and a scale of the task motion (lift height, pour tilt, unscrew angle).
struct ExpertPerturbation {
  Vec3 offset = Vec3::Zero();
  double motion_scale = 1.0;
};

// b^W for the current object pose: T_WO * b^O (4-DoF).
Pose4 BottleneckInWorld(const World& world);
// The expert's plan from b^W for the world's current object (throws for an unknown task).
std::vector<Waypoint> ExpertPlan(const World& world, const ExpertPerturbation& perturbation = {});
// Interpolates waypoints from `start` into a 20 Hz twist trajectory (screw-linear segments).
Trajectory PlanToTrajectory(const SE3& start, const std::vector<Waypoint>& plan, double dt = 0.05);

struct EpisodeResult {
  MoveResult motion;  // failure of a motion command, if any
  TaskStatus status;  // task predicate at the end
  Pose4 bottleneck;   // b^W used
};

// Streams a trajectory open-loop (set_gripper + apply_twist per step), updating `monitor`. With
// `frames`, robot.observe() before each step appends the wrist observation the step's twist
// was taken from (rendering reads the state only: the motion is the same with or without).
MoveResult ExecuteTrajectory(Robot& robot, const Trajectory& trajectory, World* world = nullptr,
                             TaskMonitor* monitor = nullptr,
                             std::vector<RgbdImage>* frames = nullptr);

// Records a demonstration in the robot's current episode: moves to b^W, runs the expert,
// returns the trajectory recorded from b^W and the task outcome. `settle_after` seconds of
// physics after the last step let the outcome settle (particles, released caps).
// With record_frames, also the wrist observation before each step (frames[t] is what the robot
// saw when it took trajectory step t: the baselines BC and VINN learn from these pairs).
struct RecordedDemo {
  Trajectory trajectory;
  EpisodeResult result;
  std::vector<RgbdImage> frames;  // one per trajectory step, or empty
};
RecordedDemo RecordDemonstration(SimRobot& robot, const ExpertPerturbation& perturbation = {},
                                 double settle_after = 0.5, bool record_frames = false);

// The approach: how the demonstrator got from an episode's start pose (World::StartPose, the
// wrist camera 70 cm above the table, where the protocol's episodes start) to b^W. The memory's
// trajectory starts at b^W; the baselines BC and VINN, which run from the start pose, need
// this segment too. A straight line with the turn slerped over it (the path of
// SimRobot::move_to) on a cosine speed profile, at rest at both ends: at most `peak_linear`
// m/s and `peak_angular` rad/s (mean 2/pi of those: ScriptedHand's unhurried 10 cm/s), at
// least `min_seconds`, one twist per dt. Integrated from `start` with IntegrateTwist it ends
// at `goal` (up to rounding).
struct ApproachProfile {
  double peak_linear = 0.15;   // m/s (SimRobot's limit 0.25, the runtime's SafetyLimits 0.5)
  double peak_angular = 0.75;  // rad/s (SimRobot 1.5, SafetyLimits 3.0)
  double min_seconds = 1.0;
};
Trajectory ApproachTrajectory(const SE3& start, const SE3& goal, double gripper, double dt = 0.05,
                              const ApproachProfile& profile = {});

// Records the approach in the robot's current episode: from the commanded pose (after a reset,
// the start pose) to b^W of the current object pose, with the gripper held at its current
// command (open, or closed on a held object); with record_frames the wrist observation before
// each step; then a blocking move_to(b^W), so the arm ends where RecordDemonstration starts.
// final_gap is the end-effector's distance from b^W before that move (m): the weld's lag.
struct RecordedApproach {
  Trajectory trajectory;
  std::vector<RgbdImage> frames;  // one per step, or empty
  MoveResult motion;
  double final_gap = 0;
};
RecordedApproach RecordApproach(SimRobot& robot, bool record_frames = true, double dt = 0.05,
                                const ApproachProfile& profile = {});

// The simulator's stand-in for a person's hand in teach mode: the poses (world T_WE) the hand
// puts the end-effector at, one per dt, with the gripper command during each step. Phase
// "bottleneck": from `start` to b^W of the current object pose (gripper open); phase
// "demonstrate": the expert's task from `start` (which should be b^W). Fed to
// SimRobot::HandStep it teaches exactly what RecordDemonstration records, through teach mode.
struct HandPath {
  std::vector<SE3> pose;
  std::vector<double> gripper;
  double dt = 0.05;
  std::size_t size() const { return pose.size(); }
};
HandPath ScriptedHand(const World& world, const SE3& start, const std::string& phase,
                      double dt = 0.05);

// Open-loop replay in the robot's current episode: moves to b^W of the current object pose,
// streams the trajectory, evaluates the task.
EpisodeResult ReplayFromBottleneck(SimRobot& robot, const Trajectory& trajectory,
                                   double settle_after = 0.5);

}  // namespace rarbot::sim
