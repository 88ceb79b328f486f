// Tests for cpp/src/robot/robot.cc and the default behaviour of the Robot interface, through a
// small kinematic robot (poses jump to their targets; twists integrate exactly).
#include "rarbot/robot.h"

#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <numbers>
#include <stdexcept>
#include <vector>

namespace rarbot {
namespace {

class KinematicRobot : public Robot {
 public:
  RgbdImage observe() override {
    RgbdImage image(2, 3);
    image.depth.assign(image.depth.size(), 0.5f);
    return image;
  }
  Pose4 ee_pose() override { return pose_; }
  MoveResult move_to(const Pose4& target) override {
    targets.push_back(target);
    MoveResult valid = ValidatePose4(target, "move_to target");
    if (!valid.ok) return valid;
    pose_ = target;
    return MoveResult::Ok();
  }
  MoveResult apply_twist(const Twist& twist, double dt) override {
    pose_ = EndEffectorFromSE3(IntegrateTwist(EndEffectorToSE3(pose_), twist, dt));
    return MoveResult::Ok();
  }
  void set_gripper(double command) override { gripper = command; }
  void stop() override { ++stops; }

  std::vector<Pose4> targets;  // every move_to call, in order
  double gripper = 0;
  int stops = 0;

 private:
  Pose4 pose_{0.4, -0.1, 0.3, 0.5};
};

TEST(Robot, DefaultMoveByComposesThroughMoveTo) {
  KinematicRobot robot;
  const Pose4 start = robot.ee_pose();
  const Pose4 d{0.1, 0.02, -0.05, 0.3};
  ASSERT_TRUE(robot.move_by(d).ok);
  ASSERT_EQ(robot.targets.size(), 1u);
  const Pose4 expected = ApplyDisplacement(start, d);
  EXPECT_EQ(robot.targets[0], expected);
  // The displacement is in the yaw frame (theta = 0.5), not the world frame.
  EXPECT_NEAR(robot.ee_pose().x, start.x + std::cos(0.5) * 0.1 - std::sin(0.5) * 0.02, 1e-15);
  EXPECT_NEAR(robot.ee_pose().y, start.y + std::sin(0.5) * 0.1 + std::cos(0.5) * 0.02, 1e-15);
  // Moving by the displacement back to the start returns there.
  ASSERT_TRUE(robot.move_by(DisplacementInEndEffector(robot.ee_pose(), start)).ok);
  EXPECT_NEAR(robot.ee_pose().x, start.x, 1e-12);
  EXPECT_NEAR(robot.ee_pose().y, start.y, 1e-12);
  EXPECT_NEAR(robot.ee_pose().z, start.z, 1e-12);
  EXPECT_NEAR(robot.ee_pose().theta, start.theta, 1e-12);
}

TEST(Robot, MoveByWithNonFiniteDisplacementFailsWithReason) {
  KinematicRobot robot;
  const Pose4 start = robot.ee_pose();
  const MoveResult r = robot.move_by({0, std::numeric_limits<double>::quiet_NaN(), 0, 0});
  EXPECT_FALSE(r.ok);
  EXPECT_NE(r.reason.find("move_to target: expected finite x, y, z, theta"), std::string::npos)
      << r.reason;
  EXPECT_EQ(robot.ee_pose(), start);
}

TEST(Robot, TwistAboutToolAxisTurnsYaw) {
  // The tool z axis points down, so a positive twist about it turns the yaw negatively.
  KinematicRobot robot;
  const double theta0 = robot.ee_pose().theta;
  ASSERT_TRUE(robot.apply_twist({Vec3::Zero(), Vec3(0, 0, 0.2)}, 1.0).ok);
  EXPECT_NEAR(robot.ee_pose().theta, theta0 - 0.2, 1e-12);
}

TEST(MoveResult, ToString) {
  EXPECT_EQ(ToString(MoveResult::Ok()), "ok");
  EXPECT_EQ(ToString(MoveResult::Fail("outside the workspace")), "failed: outside the workspace");
}

TEST(ValidatePose4, AcceptsFiniteRejectsInfinite) {
  EXPECT_TRUE(ValidatePose4({1, 2, 3, 4}, "x").ok);
  const MoveResult r = ValidatePose4({1, 2, std::numeric_limits<double>::infinity(), 4}, "goal");
  EXPECT_FALSE(r.ok);
  EXPECT_EQ(r.reason, "goal: expected finite x, y, z, theta, got Pose4(x=1, y=2, z=inf, theta=4)");
}

TEST(CheckObservation, AcceptsWellFormedImage) {
  KinematicRobot robot;
  EXPECT_NO_THROW(CheckObservation(robot.observe(), "observe"));
}

void ExpectRejected(const RgbdImage& image, const std::string& fragment) {
  try {
    CheckObservation(image, "driver.observe()");
    ADD_FAILURE() << "accepted an image that should fail with: " << fragment;
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find(fragment), std::string::npos) << e.what();
    EXPECT_EQ(std::string(e.what()).rfind("driver.observe(): ", 0), 0u) << e.what();
  }
}

TEST(CheckObservation, RejectsMalformedImages) {
  ExpectRejected(RgbdImage(), "expected a non-empty RGB-D image");
  RgbdImage short_rgb(4, 5);
  short_rgb.rgb.pop_back();
  ExpectRejected(short_rgb, "rgb holds 59 bytes, expected height*width*3 = 60");
  RgbdImage long_depth(4, 5);
  long_depth.depth.push_back(0.0f);
  ExpectRejected(long_depth, "depth holds 21 values, expected height*width = 20");
  RgbdImage nan_depth(4, 5);
  nan_depth.depth[7] = std::numeric_limits<float>::quiet_NaN();
  ExpectRejected(nan_depth, "depth[1, 2]");
  RgbdImage negative_depth(4, 5);
  negative_depth.depth[19] = -1.0f;
  ExpectRejected(negative_depth, "depth[3, 4]");
}

}  // namespace
}  // namespace rarbot
