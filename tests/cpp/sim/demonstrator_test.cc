// The scripted demonstrator: twists derived with LogSE3 reproduce the plan exactly, and an
// open-loop replay from b^W succeeds for a new object pose.
#include "rarbot/sim/demonstrator.h"

#include <gtest/gtest.h>

#include <cmath>

#include "rarbot/sim/catalog.h"

namespace rarbot::sim {
namespace {

TEST(Demonstrator, TwistsReproduceThePlan) {
  const Catalog c = Catalog::Procedural(0);
  World w(c.Get("screwbottle_train_0"));
  w.Reset(4);
  const SE3 start = EndEffectorToSE3(BottleneckInWorld(w));
  const auto plan = ExpertPlan(w);
  const Trajectory t = PlanToTrajectory(start, plan);
  EXPECT_DOUBLE_EQ(t.dt, 0.05);
  SE3 T = start;
  for (std::size_t i = 0; i < t.size(); ++i) T = IntegrateTwist(T, t.twist[i], t.dt);
  EXPECT_LT((T.translation() - plan.back().pose.translation()).norm(), 1e-9);
  EXPECT_LT((T.linear() - plan.back().pose.linear()).norm(), 1e-9);
}

// The approach: straight line and slerp on a cosine profile, from rest to rest, ending at the
// goal, its speeds the profile's peaks at most; the turn sets the duration when it is the slower.
TEST(Demonstrator, ApproachTrajectoryEndsAtTheGoalWithinThePeakSpeeds) {
  const SE3 start = EndEffectorToSE3({0.1, -0.2, 0.8, 0.3});
  const SE3 goal = EndEffectorToSE3({-0.1, 0.1, 0.2, -1.2});
  const ApproachProfile p;
  const Trajectory t = ApproachTrajectory(start, goal, 1.0, 0.05, p);
  const double distance = (goal.translation() - start.translation()).norm();
  EXPECT_EQ(t.size(),
            static_cast<std::size_t>(std::ceil(M_PI / 2 * distance / p.peak_linear / 0.05)));
  SE3 T = start;
  double v_max = 0, w_max = 0;
  for (std::size_t i = 0; i < t.size(); ++i) {
    T = IntegrateTwist(T, t.twist[i], t.dt);
    v_max = std::max(v_max, t.twist[i].v.norm());
    w_max = std::max(w_max, t.twist[i].w.norm());
    EXPECT_EQ(t.gripper[i], 1.0);
  }
  EXPECT_LT((T.translation() - goal.translation()).norm(), 1e-9);
  EXPECT_LT((T.linear() - goal.linear()).norm(), 1e-9);
  EXPECT_LE(v_max, p.peak_linear * 1.001);
  EXPECT_GT(v_max, p.peak_linear * 0.95);
  EXPECT_LE(w_max, p.peak_angular * 1.001);
  EXPECT_LT(t.twist.front().v.norm(), 0.05 * p.peak_linear);
  // A pure turn: the angular peak sets the duration.
  const Trajectory turn = ApproachTrajectory(
      start, start * ExpSE3((Vec6() << 0, 0, 0, 0, 0, 2.0).finished()), 0.0, 0.05, p);
  EXPECT_EQ(turn.size(),
            static_cast<std::size_t>(std::ceil(M_PI / 2 * 2.0 / p.peak_angular / 0.05)));
  EXPECT_THROW(ApproachTrajectory(start, goal, 0.0, 0.0), std::invalid_argument);
}

TEST(Demonstrator, BottleneckSeesTheObjectFromAbove) {
  // At b^W the object's origin is near the wrist camera's optical axis (not at the image edge)
  // and 15-60 cm below the end-effector.
  const Catalog c = Catalog::Procedural(0);
  WorldConfig cfg;
  cfg.settle_time = 0.02;  // geometry only: no need to let the physics settle
  for (const auto& o : c.Split("train")) {
    World w(o, cfg);
    w.Reset(9);
    const Pose4 b = BottleneckInWorld(w);
    const Pose4 obj = w.ObjectPose4();
    w.TeleportGripper(EndEffectorToSE3(b));
    // MuJoCo cameras look along their -z axis.
    const Vec3 in_cam = w.CameraPose("wrist").inverse() * Vec3(obj.x, obj.y, obj.z);
    const double off_axis_deg =
        std::atan2(std::hypot(in_cam.x(), in_cam.y()), -in_cam.z()) * 180 / M_PI;
    EXPECT_LT(off_axis_deg, 8.0) << o.name;
    EXPECT_GT(b.z - obj.z, 0.15) << o.name;
    EXPECT_LT(b.z - obj.z, 0.60) << o.name;
  }
}

TEST(Demonstrator, OpenLoopReplayFromANewPoseSucceeds) {
  const Catalog c = Catalog::Procedural(0);
  for (const char* name : {"can_train_0", "toaster_train_0"}) {
    auto world = std::make_shared<World>(c.Get(name));
    world->Reset(1);
    SimRobotConfig rc;
    rc.gripper_timeout = 0;
    SimRobot robot(world, rc);
    const RecordedDemo d = RecordDemonstration(robot, {}, 0.2);
    ASSERT_TRUE(d.result.status.success) << name << ": " << d.result.status.detail;
    const ObjectPlacement p = world->Reset(77);
    ASSERT_GT(std::hypot(p.x - 0, p.y - 0), 0.0);
    const EpisodeResult r = ReplayFromBottleneck(robot, d.trajectory, 0.2);
    EXPECT_TRUE(r.motion.ok) << r.motion.reason;
    EXPECT_TRUE(r.status.success) << name << ": " << r.status.detail;
  }
}

// Kinesthetic teaching in the simulator: in teach mode the arm refuses commands and follows the
// scripted hand; the readings (ReadTeach) turned into twists replay the task successfully from
// the bottleneck of the same placement, as a person's demonstration must.
TEST(Demonstrator, TaughtThroughTeachModeReplays) {
  const Catalog c = Catalog::Procedural(0);
  auto world = std::make_shared<World>(c.Get("can_train_0"));
  world->Reset(1);
  SimRobotConfig rc;
  rc.gripper_timeout = 0;
  SimRobot robot(world, rc);
  ASSERT_TRUE(robot.info().Has("teach_mode"));
  ASSERT_EQ(robot.teach_control(), &robot);
  EXPECT_FALSE(robot.HandStep(world->MocapPose(), 0, 0.05).ok);  // teach mode is off
  robot.SetTeachMode(true);
  const MoveResult refused = robot.move_to(robot.ee_pose());
  EXPECT_FALSE(refused.ok);
  EXPECT_NE(refused.reason.find("teach mode"), std::string::npos) << refused.reason;
  EXPECT_FALSE(robot.apply_twist({}, 0.05).ok);
  EXPECT_THROW(ScriptedHand(*world, world->MocapPose(), "wave"), std::invalid_argument);

  const HandPath to_b = ScriptedHand(*world, world->MocapPose(), "bottleneck");
  for (std::size_t i = 0; i < to_b.size(); ++i)
    ASSERT_TRUE(robot.HandStep(to_b.pose[i], to_b.gripper[i], to_b.dt).ok);
  const Pose4 b = BottleneckInWorld(*world);
  const TeachSample at_b = robot.ReadTeach();
  EXPECT_LT((at_b.pose_world.translation() - EndEffectorToSE3(b).translation()).norm(), 0.003);

  const HandPath demo = ScriptedHand(*world, world->MocapPose(), "demonstrate");
  ASSERT_GT(demo.size(), 20u);
  Trajectory taught;
  SE3 previous = robot.ReadTeach().pose_world;
  double t_prev = robot.ReadTeach().robot_time_s;
  for (std::size_t i = 0; i < demo.size(); ++i) {
    ASSERT_TRUE(robot.HandStep(demo.pose[i], demo.gripper[i], demo.dt).ok);
    const TeachSample s = robot.ReadTeach();
    EXPECT_NEAR(s.robot_time_s - t_prev, demo.dt, 1e-9);
    EXPECT_DOUBLE_EQ(s.gripper, demo.gripper[i]);
    taught.twist.push_back(TwistBetween(previous, s.pose_world, demo.dt));
    taught.gripper.push_back(s.gripper);
    previous = s.pose_world;
    t_prev = s.robot_time_s;
  }
  robot.SetTeachMode(false);
  EXPECT_TRUE(robot.move_to(robot.ee_pose()).ok);  // commands work again

  world->Reset(1);  // the same placement: the object back where it was taught
  const EpisodeResult r = ReplayFromBottleneck(robot, taught, 0.2);
  EXPECT_TRUE(r.motion.ok) << r.motion.reason;
  EXPECT_TRUE(r.status.success) << r.status.detail;
}

// The hand's reach to the bottleneck leaves the scene as it was, even with an object in the
// hand: the pour scenes hold a cup above their container.
TEST(Demonstrator, ScriptedReachToTheBottleneckDisturbsNothing) {
  const Catalog c = Catalog::Procedural(0);
  for (const char* name : {"mug_train_0", "bowl_train_0"}) {
    auto world = std::make_shared<World>(c.Get(name));
    world->Reset(0);
    SimRobot robot(world);
    const Pose4 before = world->ObjectPose4();
    robot.SetTeachMode(true);
    const HandPath to_b = ScriptedHand(*world, world->MocapPose(), "bottleneck");
    for (std::size_t i = 0; i < to_b.size(); ++i)
      ASSERT_TRUE(robot.HandStep(to_b.pose[i], to_b.gripper[i], to_b.dt).ok);
    const Pose4 after = world->ObjectPose4();
    EXPECT_LT(std::hypot(after.x - before.x, after.y - before.y), 0.001) << name;
    // A bowl is turned a little by the particles (its turn cannot be seen); a mug's is.
    if (c.Get(name).rotational_symmetry == 1) {
      EXPECT_LT(std::abs(WrapAngle(after.theta - before.theta)), 0.01) << name;
    }
    const Pose4 b = BottleneckInWorld(*world);
    const Vec3 reached = robot.ReadTeach().pose_world.translation();
    EXPECT_LT((reached - EndEffectorToSE3(b).translation()).norm(), 0.002) << name;
  }
}

}  // namespace
}  // namespace rarbot::sim
