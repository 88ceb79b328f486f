#include "rarbot/runtime/replay.h"

#include <gtest/gtest.h>

#include <algorithm>

#include "test_robot.h"

namespace rarbot::runtime {
namespace {

using testing::KinematicRobot;
using testing::MakeMemory;

TEST(Replay, StreamsEveryTwistAndGripperChangesOnly) {
  Memory m = MakeMemory(1, 6);
  KinematicRobot robot;
  EpisodeRecord record;
  const Pose4 start = robot.pose;
  const Status s = Replay(robot, m.demos[0].trajectory, {}, record);
  ASSERT_TRUE(s.ok()) << s.detail;
  EXPECT_EQ(record.replay_steps, 6);
  ASSERT_EQ(robot.twists.size(), 6u);
  EXPECT_EQ(robot.twists[3].v, m.demos[0].trajectory.twist[3].v);
  EXPECT_EQ(robot.gripper_commands,
            (std::vector<double>{0.0, 1.0}));  // 0 0 0 1 1 1 -> two commands
  // The gripper points down: +z in the end-effector frame is world -z.
  EXPECT_LT(robot.pose.z, start.z);
}

// A driver that clips the demonstration's twists (its own speed limit) says so, and the record
// counts the clipped steps and the largest clip.
TEST(Replay, DriverClippingIsRecorded) {
  Memory m = MakeMemory(1, 6);
  class ClippingRobot : public KinematicRobot {
    MoveResult apply_twist(const Twist& twist, double dt) override {
      MoveResult r = KinematicRobot::apply_twist(twist, dt);
      Twist executed = twist;
      if (executed.v.norm() > 0.004) executed.v *= 0.004 / executed.v.norm();
      r.executed_twist = executed;
      return r;
    }
  } robot;
  EpisodeRecord record;
  ASSERT_TRUE(Replay(robot, m.demos[0].trajectory, {}, record).ok());
  int expected = 0;
  double largest = 0;
  for (const Twist& t : m.demos[0].trajectory.twist) {
    if (t.v.norm() > 0.004) {
      ++expected;
      largest = std::max(largest, (t.v - t.v * (0.004 / t.v.norm())).cwiseAbs().maxCoeff());
    }
  }
  ASSERT_GT(expected, 0);
  EXPECT_EQ(record.replay_clipped_steps, expected);
  EXPECT_NEAR(record.replay_max_clip, largest, 1e-12);
  KinematicRobot plain;  // a driver that says nothing: nothing recorded
  ASSERT_TRUE(Replay(plain, m.demos[0].trajectory, {}, record).ok());
  EXPECT_EQ(record.replay_clipped_steps, 0);
}

TEST(Replay, SpeedLimitStopsBeforeSending) {
  Memory m = MakeMemory(1, 4);
  m.demos[0].trajectory.twist[2].v = Vec3(2.0, 0, 0);
  KinematicRobot robot;
  EpisodeRecord record;
  const Status s = Replay(robot, m.demos[0].trajectory, {}, record);
  EXPECT_EQ(s.outcome, Outcome::kSpeedLimit);
  EXPECT_NE(s.detail.find("replay step 2"), std::string::npos) << s.detail;
  EXPECT_EQ(record.replay_steps, 2);
}

TEST(Replay, AccelerationLimit) {
  Memory m = MakeMemory(1, 4);
  SafetyLimits l;
  l.max_linear_accel = 0.05;  // the first step reaches 0.005 m/s in 0.05 s from rest: 0.1 m/s^2
  KinematicRobot robot;
  EpisodeRecord record;
  EXPECT_EQ(Replay(robot, m.demos[0].trajectory, l, record).outcome, Outcome::kAccelerationLimit);
  EXPECT_EQ(record.replay_steps, 0);
}

TEST(Replay, NonFiniteTwist) {
  Memory m = MakeMemory(1, 3);
  m.demos[0].trajectory.twist[1].w.x() = std::nan("");
  KinematicRobot robot;
  EpisodeRecord record;
  EXPECT_EQ(Replay(robot, m.demos[0].trajectory, {}, record).outcome, Outcome::kNonFiniteOutput);
}

TEST(Replay, WorkspaceViolation) {
  Memory m = MakeMemory(1, 5);
  SafetyLimits l;
  l.workspace_min = Vec3(-1, -1, 0.299);  // the replay moves down from z = 0.3
  l.workspace_max = Vec3(1, 1, 1);
  KinematicRobot robot;
  EpisodeRecord record;
  EXPECT_EQ(Replay(robot, m.demos[0].trajectory, l, record).outcome, Outcome::kWorkspaceViolation);
  EXPECT_GE(robot.pose.z, 0.299);
}

TEST(Replay, WatchdogOnASlowControlStep) {
  Memory m = MakeMemory(1, 3);
  SafetyLimits l;
  l.watchdog_s = 0.01;
  KinematicRobot robot;
  robot.twist_sleep_s = 0.03;
  EpisodeRecord record;
  EXPECT_EQ(Replay(robot, m.demos[0].trajectory, l, record).outcome, Outcome::kWatchdog);
  EXPECT_EQ(record.replay_steps, 1);
}

// The watchdog reads the robot's clock, not the wall clock.
TEST(Replay, WatchdogTripsWhenTheRobotClockJumpsPastThePeriod) {
  Memory m = MakeMemory(1, 4);
  SafetyLimits l;
  l.watchdog_s = 0.5;
  KinematicRobot robot;
  robot.simulated_clock = true;
  robot.clock_jump_s = 1.0;  // each step takes dt + 1 s of robot time, no wall time at all
  EpisodeRecord record;
  const Status s = Replay(robot, m.demos[0].trajectory, l, record);
  EXPECT_EQ(s.outcome, Outcome::kWatchdog) << s.detail;
  EXPECT_NE(s.detail.find("1.050 s"), std::string::npos) << s.detail;  // dt 0.05 + 1 s
  EXPECT_EQ(record.replay_steps, 1);
}

TEST(Replay, SlowWallClockDoesNotTripTheWatchdogWhenTheRobotClockAdvancesByDt) {
  Memory m = MakeMemory(1, 3);
  SafetyLimits l;
  l.watchdog_s =
      0.08;  // above dt = 0.05 s (robot time), below the 0.12 s of wall time a step takes
  KinematicRobot robot;
  robot.simulated_clock = true;  // a simulator running 2.4x slower than real time
  robot.twist_sleep_s = 0.12;
  EpisodeRecord record;
  const Status s = Replay(robot, m.demos[0].trajectory, l, record);
  EXPECT_TRUE(s.ok()) << s.detail;
  EXPECT_EQ(record.replay_steps, 3);
}

TEST(Replay, AFailingRobotClockEndsWithAReason) {
  Memory m = MakeMemory(1, 3);
  KinematicRobot robot;
  robot.clock_throws = true;
  EpisodeRecord record;
  const Status s = Replay(robot, m.demos[0].trajectory, {}, record);
  EXPECT_EQ(s.outcome, Outcome::kRobotFailure);
  EXPECT_NE(s.detail.find("now() threw"), std::string::npos) << s.detail;
  EXPECT_TRUE(robot.twists.empty());
}

TEST(Replay, InterruptAndEmptyTrajectory) {
  Memory m = MakeMemory(1, 3);
  KinematicRobot robot;
  EpisodeRecord record;
  RequestInterrupt();
  EXPECT_EQ(Replay(robot, m.demos[0].trajectory, {}, record).outcome, Outcome::kInterrupted);
  ClearInterrupt();
  EXPECT_TRUE(robot.twists.empty());
  EXPECT_EQ(Replay(robot, DemoTrajectory{}, {}, record).outcome, Outcome::kEmptyTrajectory);
}

}  // namespace
}  // namespace rarbot::runtime
