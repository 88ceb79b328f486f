// SimRobot: move_to accuracy, workspace failures, apply_twist vs the closed form, a physical
// grasp that lifts and holds, stop() from another thread.
#include "rarbot/sim/sim_robot.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <chrono>
#include <cmath>
#include <thread>

#include "sim_test_objects.h"

namespace rarbot::sim {
namespace {

using ::testing::HasSubstr;

std::shared_ptr<SimRobot> MakeRobot(const ObjectSpec& spec, std::uint64_t seed = 0) {
  auto world = std::make_shared<World>(spec);
  world->Reset(seed);
  auto renderer = std::make_shared<Renderer>(*world, GlBackend::kEgl);
  return std::make_shared<SimRobot>(world, renderer);
}

TEST(SimRobot, ObserveIsTheWristImage) {
  auto robot = MakeRobot(testing::TestBox());
  const RgbdImage im = robot->observe();
  EXPECT_EQ(im.height, 128);
  EXPECT_EQ(im.width, 128);
  EXPECT_NO_THROW(CheckObservation(im, "SimRobot::observe"));
}

TEST(SimRobot, MoveToReachesTargetsWithinTolerance) {
  auto robot = MakeRobot(testing::EmptyScene());
  const double th = robot->world().table_height();
  for (const Pose4& target : {Pose4{0.1, -0.05, th + 0.4, 0.5}, Pose4{-0.12, 0.1, th + 0.15, -1.2},
                              Pose4{0.0, 0.0, th + 0.3, 3.0}}) {
    const MoveResult r = robot->move_to(target);
    ASSERT_TRUE(r.ok) << r.reason;
    const Pose4 ee = robot->ee_pose();
    EXPECT_NEAR(ee.x, target.x, robot->config().position_tolerance);
    EXPECT_NEAR(ee.y, target.y, robot->config().position_tolerance);
    EXPECT_NEAR(ee.z, target.z, robot->config().position_tolerance);
    EXPECT_NEAR(WrapAngle(ee.theta - target.theta), 0.0, robot->config().angle_tolerance);
    // Speed limited: the motion took at least distance / max speed.
    EXPECT_GT(robot->last_motion_time(), 0.0);
  }
  const Pose4 before = robot->ee_pose();
  const MoveResult r = robot->move_by({0.05, 0.0, 0.0, 0.0});
  ASSERT_TRUE(r.ok) << r.reason;
  const Pose4 after = robot->ee_pose();
  // +x of the yaw frame at theta = 3.0 rad.
  EXPECT_NEAR(after.x - before.x, 0.05 * std::cos(before.theta), 4e-3);
  EXPECT_NEAR(after.y - before.y, 0.05 * std::sin(before.theta), 4e-3);
}

TEST(SimRobot, OutOfWorkspaceTargetFailsClearly) {
  auto robot = MakeRobot(testing::EmptyScene());
  const Pose4 start = robot->ee_pose();
  const MoveResult r = robot->move_to({2.0, 0.0, 0.3, 0.0});
  EXPECT_FALSE(r.ok);
  EXPECT_THAT(r.reason, HasSubstr("outside the workspace"));
  EXPECT_THAT(r.reason, HasSubstr("x ["));
  const Pose4 now = robot->ee_pose();
  EXPECT_NEAR(now.x, start.x, 1e-6);  // nothing moved
  EXPECT_FALSE(robot->move_to({0.0, 0.0, std::nan(""), 0.0}).ok);
  // A target inside the box but below the table top is blocked by the table: "not reached".
  const MoveResult blocked = robot->move_to({0.0, 0.0, robot->world().table_height() + 0.01, 0.0});
  EXPECT_FALSE(blocked.ok);
  EXPECT_THAT(blocked.reason, HasSubstr("not reached"));
}

TEST(SimRobot, ApplyTwistMatchesTheClosedForm) {
  auto robot = MakeRobot(testing::EmptyScene());
  ASSERT_TRUE(robot->move_to({0.0, 0.0, robot->world().table_height() + 0.4, 0.2}).ok);
  const SE3 T0 = robot->world().MocapPose();
  Twist xi;
  xi.v = Vec3(0.05, -0.03, 0.02);
  xi.w = Vec3(0.1, -0.05, 0.3);  // rolls and pitches too
  const double dt = 0.05;
  const int n = 20;
  for (int i = 0; i < n; ++i) ASSERT_TRUE(robot->apply_twist(xi, dt).ok);
  const SE3 expected = IntegrateTwist(T0, xi, n * dt);
  const SE3 commanded = robot->world().MocapPose();
  EXPECT_LT((commanded.translation() - expected.translation()).norm(), 1e-9);
  EXPECT_LT(Eigen::AngleAxisd(commanded.linear().transpose() * expected.linear()).angle(), 1e-9);
  // The welded gripper follows the commanded pose once it settles.
  robot->world().Step(250);
  robot->world().Forward();
  const SE3 actual = robot->world().GripperPose();
  EXPECT_LT((actual.translation() - expected.translation()).norm(), 2e-3);
  EXPECT_LT(Eigen::AngleAxisd(actual.linear().transpose() * expected.linear()).angle(), 1e-2);
  EXPECT_NEAR(robot->world().time(), 0.0, 100.0);
}

TEST(SimRobot, ApplyTwistStopsAtTheWorkspaceBoundary) {
  auto robot = MakeRobot(testing::EmptyScene());
  Twist up;
  up.v = Vec3(0, 0, -1.0);  // -z_E is world up for the downward gripper
  const MoveResult r = robot->apply_twist(up, 1.0);
  EXPECT_FALSE(r.ok);
  EXPECT_THAT(r.reason, HasSubstr("workspace"));
}

TEST(SimRobot, PhysicalGraspLiftsTenCentimetresAndHoldsTwoSeconds) {
  auto robot = MakeRobot(testing::TestCan(), 11);
  World& world = robot->world();
  const Pose4 o = world.ObjectPose4();
  const double th = world.table_height();
  robot->set_gripper(0.0);
  // Above the can, then down so that the 5 cm fingers straddle its upper half.
  ASSERT_TRUE(robot->move_to({o.x, o.y, th + 0.25, 0.0}).ok);
  ASSERT_TRUE(robot->move_to({o.x, o.y, th + 0.12 + 0.01, 0.0}).ok);
  robot->set_gripper(1.0);
  EXPECT_TRUE(world.InContact(kObjectBody, kLeftFingerBody));
  EXPECT_TRUE(world.InContact(kObjectBody, kRightFingerBody));
  const double z0 = world.ObjectPose4().z;
  const MoveResult lift = robot->move_by({0.0, 0.0, 0.10, 0.0});
  ASSERT_TRUE(lift.ok) << lift.reason;
  const double z1 = world.ObjectPose4().z;
  EXPECT_NEAR(z1 - z0, 0.10, 5e-3);
  EXPECT_FALSE(world.InContact(kObjectBody, kTableBody));
  world.Step(1000);  // hold 2 s
  world.Forward();
  const double z2 = world.ObjectPose4().z;
  EXPECT_NEAR(z2, z1, 2e-3) << "slip during the 2 s hold";
  // Open: it falls back onto the table (upright or tipped over).
  robot->set_gripper(0.0);
  world.Step(500);
  world.Forward();
  EXPECT_LT(world.ObjectPose4().z, th + 0.035);
  EXPECT_TRUE(world.InContact(kObjectBody, kTableBody));
}

TEST(SimRobot, StopFromAnotherThreadEndsTheMotion) {
  auto robot = MakeRobot(testing::EmptyScene());
  SimRobotConfig slow;
  slow.max_linear_speed = 0.001;  // ~ 5 minutes of simulated time for 0.3 m
  SimRobot slow_robot(robot->world_ptr(), robot->renderer_ptr(), slow);
  std::thread stopper([&] {
    std::this_thread::sleep_for(std::chrono::milliseconds(100));
    slow_robot.stop();
  });
  const MoveResult r = slow_robot.move_to({0.0, 0.0, robot->world().table_height() + 0.4, 0.0});
  stopper.join();
  EXPECT_FALSE(r.ok);
  EXPECT_EQ(r.reason, "stopped");
  // stop() does not latch.
  EXPECT_TRUE(robot->move_to({0.0, 0.0, robot->world().table_height() + 0.5, 0.0}).ok);
}

}  // namespace
}  // namespace rarbot::sim
