// The scripted demonstrator: twists derived with LogSE3 reproduce the plan exactly, and an
// open-loop replay from b^W succeeds for a new object pose.
#include "rarbot/sim/demonstrator.h"

#include <gtest/gtest.h>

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

}  // namespace
}  // namespace rarbot::sim
