// World: MJCF assembly and compilation, reset reproducibility, placement, held-object grasp.
#include "rarbot/sim/world.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>
#include <mujoco/mujoco.h>

#include <cmath>

#include "sim_test_objects.h"

namespace rarbot::sim {
namespace {

using testing::EmptyScene;
using ::testing::HasSubstr;
using testing::TestBox;

TEST(World, EmptySceneHasTableGripperAndCameras) {
  World world(EmptyScene());
  EXPECT_FALSE(world.has_object());
  EXPECT_GE(world.CameraId(kWristCamera), 0);
  EXPECT_GE(world.CameraId(kThirdPersonCamera), 0);
  EXPECT_NEAR(world.dt(), 0.002, 1e-12);
  // Settings the grasp needs (notes/mujoco-headless.md).
  EXPECT_EQ(world.model()->opt.cone, mjCONE_ELLIPTIC);
  EXPECT_DOUBLE_EQ(world.model()->opt.impratio, 10.0);
  EXPECT_EQ(world.model()->opt.noslip_iterations, 10);
  EXPECT_TRUE(world.model()->opt.enableflags & mjENBL_MULTICCD);
  // The table fits the wrist camera's view from 70 cm: half extent < 0.70 tan(21 deg).
  EXPECT_LT(world.table_half_x(), 0.70 * std::tan(21.0 * M_PI / 180.0));
  EXPECT_GT(world.table_half_x(), 0.2);
}

TEST(World, StartPoseIs70cmAboveTheTableGripperDown) {
  World world(TestBox());
  world.Reset(1);
  const Pose4 ee = world.EePose();
  const Pose4 start = world.StartPose();
  EXPECT_NEAR(ee.x, start.x, 2e-3);
  EXPECT_NEAR(ee.y, start.y, 2e-3);
  EXPECT_NEAR(ee.z, world.table_height() + 0.70, 2e-3);
  // The wrist camera is 70 cm above the table centre.
  const Vec3 cam = world.CameraPose(kWristCamera).translation();
  EXPECT_NEAR(cam.x(), 0.0, 2e-3);
  EXPECT_NEAR(cam.y(), 0.0, 2e-3);
  EXPECT_NEAR(cam.z(), world.table_height() + 0.70, 2e-3);
  EXPECT_NEAR(ee.theta, 0.0, 1e-2);
  const SE3 T = world.GripperPose();
  EXPECT_NEAR(T.linear().col(2).z(), -1.0, 1e-3);  // +z_E points down
  EXPECT_NEAR(world.GripperOpening(), world.config().gripper.max_opening, 2e-3);
}

TEST(World, WristCameraPositionIsWhereTheRenderedCameraIs) {
  World world(TestBox());
  world.Reset(1);
  for (const Pose4 ee :
       {Pose4{0.05, -0.02, 0.3, 0.0}, Pose4{-0.1, 0.04, 0.25, 2.1}, Pose4{0.02, 0.1, 0.4, -1.2}}) {
    world.TeleportGripper(EndEffectorToSE3(ee));
    world.Kinematics();  // the camera frame, as the renderer updates it
    const Vec3 rendered = world.CameraPose(kWristCamera).translation();
    EXPECT_LT((WristCameraPosition(ee, world.config()) - rendered).norm(), 1e-6) << ee.theta;
    const Pose4 above = EndEffectorWithCameraAbove(0.03, -0.04, ee.z, ee.theta, world.config());
    world.TeleportGripper(EndEffectorToSE3(above));
    world.Kinematics();
    const Vec3 cam = world.CameraPose(kWristCamera).translation();
    EXPECT_NEAR(cam.x(), 0.03, 1e-6);
    EXPECT_NEAR(cam.y(), -0.04, 1e-6);
    EXPECT_NEAR(above.theta, ee.theta, 1e-12);
  }
}

TEST(World, ResetIsReproducibleAndWithinRanges) {
  World a(TestBox()), b(TestBox());
  const ObjectPlacement pa = a.Reset(42), pb = b.Reset(42);
  EXPECT_EQ(pa.x, pb.x);
  EXPECT_EQ(pa.theta, pb.theta);
  EXPECT_EQ(0, std::memcmp(a.data()->qpos, b.data()->qpos, sizeof(mjtNum) * a.model()->nq));
  const ObjectPlacement pc = a.Reset(43);
  EXPECT_NE(pa.x, pc.x);
  for (std::uint64_t seed = 0; seed < 20; ++seed) {
    const ObjectPlacement p = a.Reset(seed);
    EXPECT_LE(std::abs(p.x), a.config().object_x_range);
    EXPECT_LE(std::abs(p.y), a.config().object_y_range);
    EXPECT_LE(std::abs(p.theta), a.config().object_yaw_range);
    // The object rests on the table at the placement.
    const Pose4 o = a.ObjectPose4();
    EXPECT_NEAR(o.x, p.x, 2e-3);
    EXPECT_NEAR(o.y, p.y, 2e-3);
    EXPECT_NEAR(o.z, a.table_height(), 2e-3);
    EXPECT_NEAR(WrapAngle(o.theta - p.theta), 0.0, 1e-2);
    EXPECT_TRUE(a.InContact(kObjectBody, kTableBody));
  }
}

TEST(World, FixedObjectIsPlacedThroughTheModel) {
  ObjectSpec spec = TestBox();
  spec.free_joint = false;
  World world(spec);
  world.ResetTo({0.05, -0.04, 0.3});
  const Pose4 o = world.ObjectPose4();
  EXPECT_NEAR(o.x, 0.05, 1e-9);
  EXPECT_NEAR(o.y, -0.04, 1e-9);
  EXPECT_NEAR(o.theta, 0.3, 1e-9);
}

TEST(World, BadFragmentFailsWithMujocoMessageAndObjectName) {
  ObjectSpec spec = TestBox();
  spec.name = "broken_thing";
  spec.mjcf_body = "<geom name=\"object_geom\" type=\"box\" size=\"0.1 oops\"/>";
  try {
    World world(spec);
    FAIL() << "expected a compile error";
  } catch (const std::runtime_error& e) {
    EXPECT_THAT(e.what(), HasSubstr("broken_thing"));
    EXPECT_THAT(e.what(), HasSubstr("does not compile"));
    EXPECT_THAT(e.what(), HasSubstr("MuJoCo:"));
  }
  spec.mjcf_body = "<geom type=\"box\" size=\"0.01 0.01 0.01\"><unclosed></geom>";
  EXPECT_THROW(World{spec}, std::runtime_error);
}

TEST(World, UnknownNamesThrowNamingThem) {
  World world(EmptyScene());
  try {
    world.BodyPose("no_such_body");
    FAIL();
  } catch (const std::out_of_range& e) {
    EXPECT_THAT(e.what(), HasSubstr("no_such_body"));
  }
  EXPECT_THROW(world.ObjectPose(), std::logic_error);
}

TEST(World, HeldObjectIsGraspedPhysicallyAtReset) {
  ObjectSpec spec = TestBox();
  // A 4 cm cube between the fingers, its centre 3 cm below the finger base.
  spec.held_body =
      "<geom name=\"held_geom\" type=\"box\" size=\"0.02 0.02 0.02\" mass=\"0.08\" rgba=\"0.9 0.8 "
      "0.2 1\"/>";
  spec.held_in_gripper = {0.0, 0.0, -0.03, 0.0};
  World world(spec);
  world.Reset(3);
  EXPECT_GE(world.model()->body_jntnum[world.BodyId(kHeldBody)], 1);  // free, not welded
  EXPECT_TRUE(world.InContact(kHeldBody, kLeftFingerBody));
  EXPECT_TRUE(world.InContact(kHeldBody, kRightFingerBody));
  EXPECT_NEAR(world.GripperOpening(), 0.04, 3e-3);
  const Vec3 before = world.BodyPose(kHeldBody).translation();
  world.Step(500);  // 1 s
  world.Forward();
  const Vec3 after = world.BodyPose(kHeldBody).translation();
  EXPECT_LT((after - before).norm(), 2e-3);
  EXPECT_NEAR(after.z(), world.EePose().z - 0.03, 3e-3);
}

TEST(World, ParticlesStartInTheHeldBodyFrame) {
  ObjectSpec spec = TestBox();
  spec.held_body = "<geom name=\"held_geom\" type=\"box\" size=\"0.02 0.02 0.02\" mass=\"0.08\"/>";
  spec.held_in_gripper = {0.0, 0.0, -0.03, 0.0};
  spec.mjcf_world =
      "<body name=\"particle_0\" pos=\"0 0 0.03\"><freejoint/><geom type=\"sphere\" size=\"0.005\" "
      "mass=\"0.002\"/></body>";
  World world(spec);
  world.Reset(0);
  const Vec3 p = world.BodyPose("particle_0").translation();
  const Vec3 h = world.BodyPose(kHeldBody).translation();
  EXPECT_NEAR(p.x(), h.x(), 3e-3);
  EXPECT_NEAR(p.y(), h.y(), 3e-3);
  EXPECT_NEAR(p.z(), h.z() + 0.025, 4e-3);  // resting on the cube's top face
}

TEST(World, TranslationOnlyParticlesAreFloatingBodies) {
  // Particles with x/y/z slide joints (the catalog's frictionless pour spheres) are placed in
  // the held body's frame like free ones, and SetFloatingBodyPose moves them.
  ObjectSpec spec = TestBox();
  spec.held_body = "<geom name=\"held_geom\" type=\"box\" size=\"0.02 0.02 0.02\" mass=\"0.08\"/>";
  spec.held_in_gripper = {0.0, 0.0, -0.03, 0.0};
  spec.mjcf_world =
      "<body name=\"particle_0\" pos=\"0 0 0.03\"><joint type=\"slide\" axis=\"1 0 0\"/>"
      "<joint type=\"slide\" axis=\"0 1 0\"/><joint type=\"slide\" axis=\"0 0 1\"/>"
      "<geom type=\"sphere\" size=\"0.005\" mass=\"0.002\" condim=\"1\"/></body>";
  World world(spec);
  world.Reset(0);
  const Vec3 h = world.BodyPose(kHeldBody).translation();
  Vec3 p = world.BodyPose("particle_0").translation();
  EXPECT_NEAR(p.x(), h.x(), 3e-3);
  EXPECT_NEAR(p.y(), h.y(), 3e-3);
  EXPECT_NEAR(p.z(), h.z() + 0.025, 4e-3);
  SE3 T = SE3::Identity();
  T.translation() = Vec3(0.1, -0.05, 0.2);
  world.SetFloatingBodyPose(world.BodyId("particle_0"), T);
  world.Forward();
  p = world.BodyPose("particle_0").translation();
  EXPECT_LT((p - T.translation()).norm(), 1e-9);
  EXPECT_THROW(world.SetFloatingBodyPose(world.BodyId(kTableBody), T), std::invalid_argument);
}

TEST(World, ParticleBodiesMustFloat) {
  ObjectSpec spec = TestBox();
  spec.mjcf_world =
      "<body name=\"particle_0\" pos=\"0 0 0.03\"><joint type=\"slide\" axis=\"1 0 0\"/>"
      "<geom type=\"sphere\" size=\"0.005\" mass=\"0.002\"/></body>";
  try {
    World world(spec);
    FAIL() << "a particle with one slide joint was accepted";
  } catch (const std::runtime_error& e) {
    EXPECT_THAT(e.what(), HasSubstr("particle_0"));
    EXPECT_THAT(e.what(), HasSubstr("three slide joints"));
  }
}

TEST(World, ContactOverflowThrowsInsteadOfDroppingContacts) {
  // One object made of 320 small spheres resting on the table: more contacts than the scene's
  // nconmax (300). MuJoCo alone would drop the excess with only a warning counter.
  ObjectSpec spec = TestBox();
  spec.mjcf_body.clear();
  for (int i = 0; i < 320; ++i) {
    const double x = -0.17 + 0.011 * (i % 32), y = -0.06 + 0.011 * (i / 32);
    spec.mjcf_body += "<geom type=\"sphere\" size=\"0.005\" pos=\"" + std::to_string(x) + " " +
                      std::to_string(y) + " 0.0049\" mass=\"0.001\" condim=\"1\"/>";
  }
  World world(spec);
  try {
    world.Step(2);
    FAIL() << "no error past nconmax";
  } catch (const std::runtime_error& e) {
    EXPECT_THAT(e.what(), HasSubstr("contacts"));
    EXPECT_THAT(e.what(), HasSubstr("nconmax"));
  }
}

TEST(World, StepAdvancesTime) {
  World world(EmptyScene());
  world.Reset(0);
  const double t = world.time();
  world.Step(10);
  EXPECT_NEAR(world.time() - t, 0.02, 1e-9);
}

}  // namespace
}  // namespace rarbot::sim
