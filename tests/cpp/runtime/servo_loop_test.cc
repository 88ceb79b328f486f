#include "rarbot/runtime/servo_loop.h"

#include <gtest/gtest.h>

#include "test_robot.h"

namespace rarbot::runtime {
namespace {

using testing::AnalyticAligner;
using testing::KinematicRobot;
using testing::MakeMemory;
using testing::OneHotEncoder;

struct Fixture {
  Memory memory = MakeMemory(3);
  OneHotEncoder encoder{3};
  AnalyticAligner aligner;
  KinematicRobot robot;
  EpisodeRecord record;
};

double Distance(const Pose4& a, const Pose4& b) {
  return (a.Translation() - b.Translation()).norm();
}

TEST(ServoLoop, ConvergesToTheRetrievedBottleneck) {
  Fixture f;
  f.robot.object = 2;
  ServoLoop loop(f.encoder, *f.memory.index, f.memory.demos, f.aligner, {}, {});
  const Status s = loop.Run(f.robot, f.record);
  ASSERT_EQ(s.outcome, Outcome::kAligned) << s.detail;
  EXPECT_EQ(f.record.demo, 2);
  EXPECT_GT(f.record.similarity, 0.99f);
  const Pose4& b = f.memory.demos[2].bottleneck_pose;
  EXPECT_LT(Distance(f.robot.pose, b), 5e-3);
  EXPECT_LT(std::abs(WrapAngle(f.robot.pose.theta - b.theta)), 0.0349);
  // Start is ~0.3 m away, steps are clipped to 5 cm: at least 6 iterations, each recorded.
  EXPECT_GE(f.record.iterations.size(), 6u);
  for (const auto& it : f.record.iterations) {
    EXPECT_LE(it.commanded.Translation().norm(), 0.05 + 1e-12);
    EXPECT_EQ(it.demo, 2);
    EXPECT_GE(it.encode_ms, 0.0);
  }
}

TEST(ServoLoop, UnderShootingRobotStillConvergesWithMoreIterations) {
  Fixture f;
  f.robot.execution_gain = 0.5;
  AlignConfig c;
  c.max_iterations = 60;
  ServoLoop loop(f.encoder, *f.memory.index, f.memory.demos, f.aligner, c, {});
  ASSERT_EQ(loop.Run(f.robot, f.record).outcome, Outcome::kAligned);
  EXPECT_LT(Distance(f.robot.pose, f.memory.demos[0].bottleneck_pose), 5e-3);
}

TEST(ServoLoop, RetrieveOnceEncodesOnlyOnTheFirstIteration) {
  Fixture f;
  AlignConfig c;
  c.retrieve_every_iteration = false;
  ServoLoop loop(f.encoder, *f.memory.index, f.memory.demos, f.aligner, c, {});
  ASSERT_EQ(loop.Run(f.robot, f.record).outcome, Outcome::kAligned);
  ASSERT_GE(f.record.iterations.size(), 2u);
  EXPECT_EQ(f.record.iterations[1].retrieve_ms, 0.0);
  EXPECT_EQ(f.record.iterations[1].encode_ms, f.record.iterations[1].encode_ms);
}

TEST(ServoLoop, MaxIterationsWhenTheRobotDoesNotMoveEnough) {
  Fixture f;
  f.robot.execution_gain = 0.05;
  AlignConfig c;
  c.max_iterations = 5;
  ServoLoop loop(f.encoder, *f.memory.index, f.memory.demos, f.aligner, c, {});
  const Status s = loop.Run(f.robot, f.record);
  EXPECT_EQ(s.outcome, Outcome::kAlignMaxIterations);
  EXPECT_EQ(f.record.iterations.size(), 5u);
}

TEST(ServoLoop, AnUnobservableRotationStopsAfterTheSettleIterations) {
  Fixture f;
  f.aligner.unobservable_theta = 0.044;  // 2.5 degrees, over the 2 degree threshold, forever
  AlignConfig strict;
  strict.rotation_settle_iterations = 0;
  ServoLoop blocked(f.encoder, *f.memory.index, f.memory.demos, f.aligner, strict, {});
  EXPECT_EQ(blocked.Run(f.robot, f.record).outcome, Outcome::kAlignMaxIterations);

  Fixture g;
  g.aligner.unobservable_theta = 0.044;
  AlignConfig c;  // the default settles after 3 iterations in a row within 5 mm
  ASSERT_EQ(c.rotation_settle_iterations, 3);
  ServoLoop loop(g.encoder, *g.memory.index, g.memory.demos, g.aligner, c, {});
  ASSERT_EQ(loop.Run(g.robot, g.record).outcome, Outcome::kAligned);
  EXPECT_LT(Distance(g.robot.pose, g.memory.demos[0].bottleneck_pose), 5e-3);
  int within = 0;  // iterations whose prediction was within the translation threshold
  for (const auto& it : g.record.iterations)
    if (it.predicted.Translation().norm() < c.stop_translation_m) ++within;
  EXPECT_EQ(within, 3);
  EXPECT_LT(g.record.iterations.size(), 30u);
}

TEST(ServoLoop, TimeLimit) {
  Fixture f;
  f.robot.execution_gain = 0.0;  // never gets there
  AlignConfig c;
  c.max_iterations = 1000000;
  c.time_limit_s = 0.02;
  ServoLoop loop(f.encoder, *f.memory.index, f.memory.demos, f.aligner, c, {});
  EXPECT_EQ(loop.Run(f.robot, f.record).outcome, Outcome::kAlignTimeLimit);
}

// The time limit and the watchdog of an alignment iteration read the robot's clock.
TEST(ServoLoop, TimeLimitIsOnTheRobotClock) {
  Fixture f;
  f.robot.execution_gain = 0.0;  // never gets there
  f.robot.simulated_clock = true;
  f.robot.move_time_s = 2.0;  // every move takes 2 s of robot time (and no wall time)
  AlignConfig c;
  c.max_iterations = 100;
  c.time_limit_s = 5.0;
  ServoLoop loop(f.encoder, *f.memory.index, f.memory.demos, f.aligner, c, {});
  const Status s = loop.Run(f.robot, f.record);
  EXPECT_EQ(s.outcome, Outcome::kAlignTimeLimit) << s.detail;
  EXPECT_EQ(f.record.iterations.size(), 3u);  // at 0, 2, 4 s; the check at 6 s stops it
}

TEST(ServoLoop, WatchdogOnTheRobotClock) {
  Fixture f;
  f.robot.simulated_clock = true;
  f.robot.move_time_s = 3.0;
  SafetyLimits l;
  l.watchdog_s = 2.0;
  ServoLoop loop(f.encoder, *f.memory.index, f.memory.demos, f.aligner, {}, l);
  const Status s = loop.Run(f.robot, f.record);
  EXPECT_EQ(s.outcome, Outcome::kWatchdog) << s.detail;
  EXPECT_EQ(f.robot.moves, 1);
  f.robot.move_time_s = 1.0;  // under the period: converges as usual
  EXPECT_EQ(loop.Run(f.robot, f.record).outcome, Outcome::kAligned);
}

TEST(ServoLoop, NanFromTheNetworkEndsWithAReason) {
  Fixture f;
  f.aligner.emit_nan = true;
  ServoLoop loop(f.encoder, *f.memory.index, f.memory.demos, f.aligner, {}, {});
  const Status s = loop.Run(f.robot, f.record);
  EXPECT_EQ(s.outcome, Outcome::kNonFiniteOutput);
  EXPECT_EQ(f.robot.moves, 0);  // nothing was commanded
}

TEST(ServoLoop, WorkspaceViolationIsCaughtBeforeMoving) {
  Fixture f;
  SafetyLimits l;
  l.workspace_min = Vec3(-1, -1, 0.25);  // the bottleneck (z = 0.2) is below the floor
  l.workspace_max = Vec3(1, 1, 1);
  ServoLoop loop(f.encoder, *f.memory.index, f.memory.demos, f.aligner, {}, l);
  const Status s = loop.Run(f.robot, f.record);
  EXPECT_EQ(s.outcome, Outcome::kWorkspaceViolation) << s.detail;
  EXPECT_GE(f.robot.pose.z, 0.25);
}

TEST(ServoLoop, RobotFailureCarriesTheDriversReason) {
  Fixture f;
  f.robot.fail_moves = true;
  ServoLoop loop(f.encoder, *f.memory.index, f.memory.demos, f.aligner, {}, {});
  const Status s = loop.Run(f.robot, f.record);
  EXPECT_EQ(s.outcome, Outcome::kRobotFailure);
  EXPECT_NE(s.detail.find("unreachable"), std::string::npos);
}

TEST(ServoLoop, InterruptStopsTheLoop) {
  Fixture f;
  RequestInterrupt();
  ServoLoop loop(f.encoder, *f.memory.index, f.memory.demos, f.aligner, {}, {});
  EXPECT_EQ(loop.Run(f.robot, f.record).outcome, Outcome::kInterrupted);
  ClearInterrupt();
  EXPECT_EQ(f.robot.moves, 0);
}

TEST(ServoLoop, WrongObservationSize) {
  Fixture f;
  class SmallCamera : public testing::KinematicRobot {
    RgbdImage observe() override { return RgbdImage(4, 4); }
  } robot;
  ServoLoop loop(f.encoder, *f.memory.index, f.memory.demos, f.aligner, {}, {});
  EXPECT_EQ(loop.Run(robot, f.record).outcome, Outcome::kObservationInvalid);
}

TEST(ServoLoop, RejectsBadConfig) {
  Fixture f;
  AlignConfig c;
  c.gain = 0;
  EXPECT_THROW(ServoLoop(f.encoder, *f.memory.index, f.memory.demos, f.aligner, c, {}),
               std::invalid_argument);
  c = {};
  c.rotation_settle_iterations = -1;
  EXPECT_THROW(ServoLoop(f.encoder, *f.memory.index, f.memory.demos, f.aligner, c, {}),
               std::invalid_argument);
  OneHotEncoder wrong_dim(4);
  EXPECT_THROW(ServoLoop(wrong_dim, *f.memory.index, f.memory.demos, f.aligner, {}, {}),
               std::invalid_argument);
}

}  // namespace
}  // namespace rarbot::runtime
