// Task predicates through real contact physics: for each task a scripted expert run succeeds
// and a scripted near miss (offset approach or too small a motion) fails.
#include "rarbot/sim/tasks.h"

#include <gtest/gtest.h>

#include "rarbot/sim/catalog.h"
#include "rarbot/sim/demonstrator.h"

namespace rarbot::sim {
namespace {

TaskStatus RunExpert(const std::string& name, const ExpertPerturbation& p) {
  const Catalog c = Catalog::Procedural(0);
  auto world = std::make_shared<World>(c.Get(name));
  world->Reset(11);
  SimRobotConfig rc;
  rc.gripper_timeout = 0;  // streamed gripper commands, as in replay
  SimRobot robot(world, rc);
  const RecordedDemo d = RecordDemonstration(robot, p, 0.3);
  EXPECT_TRUE(d.result.motion.ok) << d.result.motion.reason;
  return d.result.status;
}

struct Case {
  const char* object;
  ExpertPerturbation near_miss;
};

class TaskPhysics : public ::testing::TestWithParam<Case> {};

TEST_P(TaskPhysics, ExpertSucceedsNearMissFails) {
  const Case& c = GetParam();
  const TaskStatus ok = RunExpert(c.object, {});
  EXPECT_TRUE(ok.success) << c.object << ": " << ok.detail;
  EXPECT_DOUBLE_EQ(ok.progress, 1.0);
  const TaskStatus miss = RunExpert(c.object, c.near_miss);
  EXPECT_FALSE(miss.success) << c.object << " near miss: " << miss.detail;
  EXPECT_LT(miss.progress, 1.0);
}

INSTANTIATE_TEST_SUITE_P(
    Tasks, TaskPhysics,
    ::testing::Values(Case{"can_train_0", {Vec3::Zero(), 0.5}},           // lifted 7 cm only
                      Case{"bottle_train_0", {Vec3(0.02, 0, 0), 1.0}},    // cap on the rim
                      Case{"toaster_train_0", {Vec3(0, 0.035, 0), 1.0}},  // slice on the wall
                      Case{"screwbottle_train_0", {Vec3::Zero(), 0.6}},   // turned too little
                      // Pours (~1.5 s CPU each run): beside the container, clear of its rim.
                      Case{"mug_train_0", {Vec3(0.12, 0, 0), 1.0}},
                      Case{"bowl_train_0", {Vec3(0.14, 0, 0), 1.0}},
                      Case{"pan_train_0", {Vec3(0.17, 0, 0), 1.0}}),
    [](const auto& info) {
      return std::string(info.param.object).substr(0, std::string(info.param.object).find('_'));
    });

// The particles leave the held cup by gravity and contact and come to rest ON the container's
// 8 mm bottom disc (stiff particle contacts), not sunk into it or into the table under it.
TEST(PourPhysics, ParticlesRestOnTheContainerBottom) {
  const Catalog c = Catalog::Procedural(0);
  auto world = std::make_shared<World>(c.Get("bowl_train_0"));
  world->Reset(11);
  SimRobotConfig rc;
  rc.gripper_timeout = 0;
  SimRobot robot(world, rc);
  const RecordedDemo d = RecordDemonstration(robot, {}, 0.3);
  ASSERT_TRUE(d.result.status.success) << d.result.status.detail;
  const double r = world->object().params.at("particle_radius");
  const SE3 T_OW = world->ObjectPose().inverse();
  int in_container = 0;
  for (int i = 0; i < 20; ++i) {
    const Vec3 p = T_OW * world->BodyPose("particle_" + std::to_string(i)).translation();
    if (p.head<2>().norm() > world->object().params.at("opening_radius")) continue;
    ++in_container;
    EXPECT_GT(p.z(), 0.008 + r - 1e-3) << "particle " << i << " sank into the bottom";
  }
  EXPECT_GE(in_container, 12);
}

TEST(TaskMonitor, GraspNeedsTheHoldTime) {
  const Catalog c = Catalog::Procedural(0);
  auto world = std::make_shared<World>(c.Get("box_train_0"));
  world->Reset(2);
  SimRobotConfig rc;
  rc.gripper_timeout = 0;
  SimRobot robot(world, rc);
  TaskMonitor monitor(*world);
  ASSERT_TRUE(robot.move_to(BottleneckInWorld(*world)).ok);
  Trajectory t = PlanToTrajectory(world->MocapPose(), ExpertPlan(*world));
  // Cut the final hold short: the box is lifted, but for well under the 2 s hold.
  const std::size_t cut = t.size() - 40;
  t.twist.resize(cut);
  t.gripper.resize(cut);
  ASSERT_TRUE(ExecuteTrajectory(robot, t, world.get(), &monitor).ok);
  EXPECT_FALSE(monitor.Status().success) << monitor.Status().detail;
  EXPECT_TRUE(EvaluateTaskNow(*world, 0.0).success);  // lifted right now, just not long enough
}

TEST(TaskMonitor, AGraspThatMetTheHoldAndDroppedLaterStaysASuccessAndSaysSo) {
  const Catalog c = Catalog::Procedural(0);
  auto world = std::make_shared<World>(c.Get("box_train_0"));
  world->Reset(2);
  SimRobotConfig rc;
  rc.gripper_timeout = 0;
  SimRobot robot(world, rc);
  TaskMonitor monitor(*world);
  ASSERT_TRUE(robot.move_to(BottleneckInWorld(*world)).ok);
  const Trajectory t = PlanToTrajectory(world->MocapPose(), ExpertPlan(*world));
  ASSERT_TRUE(ExecuteTrajectory(robot, t, world.get(), &monitor).ok);
  ASSERT_TRUE(monitor.Status().success) << monitor.Status().detail;
  EXPECT_EQ(monitor.Status().detail.find("dropped"), std::string::npos);
  world->SetGripperCommand(0.0);  // let go: the box falls back to the table
  for (int i = 0; i < 500; ++i) {
    world->Step();
    monitor.Update(*world);
  }
  const TaskStatus s = monitor.Status();
  EXPECT_TRUE(s.success) << s.detail;  // the paper's criterion was met
  EXPECT_EQ(s.progress, 1.0);
  EXPECT_NE(s.detail.find("met earlier"), std::string::npos) << s.detail;
  EXPECT_NE(s.detail.find("dropped since"), std::string::npos) << s.detail;
  EXPECT_FALSE(EvaluateTaskNow(*world, 0.0).success);
}

TEST(TaskMonitor, UntouchedSceneIsNoSuccess) {
  const Catalog c = Catalog::Procedural(0);
  for (const char* name :
       {"can_train_0", "bottle_train_0", "toaster_train_0", "screwbottle_train_0", "mug_train_0"}) {
    WorldConfig cfg;
    cfg.settle_time = 0.05;
    World w(c.Get(name), cfg);
    w.Reset(5);
    TaskMonitor m(w);
    w.Step(100);
    m.Update(w);
    EXPECT_FALSE(m.Status().success) << name << ": " << m.Status().detail;
  }
}

}  // namespace
}  // namespace rarbot::sim
