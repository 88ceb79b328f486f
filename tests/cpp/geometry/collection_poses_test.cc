#include "rarbot/collection_poses.h"

#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <stdexcept>
#include <string>

#include "rarbot/robot.h"

namespace rarbot {
namespace {

SamplingRegion WideRegion() {
  SamplingRegion r;
  r.x_min = -5;
  r.x_max = 5;
  r.y_min = -5;
  r.y_max = 5;
  r.z_max = 0.9;
  r.camera_in_yaw_frame = Vec3(0.06, 0.0, 0.02);
  r.tan_half_fovy = std::tan(21.0 * M_PI / 180.0);
  r.view_surface_z = 0.05;
  return r;
}

TEST(CollectionPoses, DeterministicInsideTheRegionAndZRange) {
  SamplingRegion r = WideRegion();
  r.x_min = -0.2;
  r.x_max = 0.1;
  r.y_min = -0.1;
  r.y_max = 0.3;
  const Pose4 b{0.0, 0.1, 0.25, 0.4};
  const PoseSampler s;
  const auto a = SampleCollectionPoses(r, b, 400, 7, s);
  const auto again = SampleCollectionPoses(r, b, 400, 7, s);
  const auto other = SampleCollectionPoses(r, b, 400, 8, s);
  ASSERT_EQ(a.size(), 400u);
  int differs = 0;
  for (size_t i = 0; i < a.size(); ++i) {
    EXPECT_EQ(a[i].x, again[i].x);
    EXPECT_EQ(a[i].theta, again[i].theta);
    differs += a[i].x != other[i].x;
    EXPECT_GE(a[i].x, r.x_min);
    EXPECT_LE(a[i].x, r.x_max);
    EXPECT_GE(a[i].y, r.y_min);
    EXPECT_LE(a[i].y, r.y_max);
    EXPECT_GE(a[i].z, b.z + s.min_height_above_bottleneck - 1e-12);
    EXPECT_LE(a[i].z, r.z_max + 1e-12);
    EXPECT_LE(std::abs(a[i].theta), M_PI + 1e-12);
  }
  EXPECT_GT(differs, 390);
}

// Far poses keep the bottleneck's view centre (the surface point under the camera at b) inside
// the camera's field of view, whatever the yaw: the point's horizontal distance from the camera
// is at most the camera's height above the surface times tan(fovy / 2) * far_view_fraction.
TEST(CollectionPoses, FarPosesKeepTheBottleneckInView) {
  const SamplingRegion r = WideRegion();
  PoseSampler s;
  s.near_fraction = 0;
  const Pose4 b{0.3, -0.2, 0.2, -1.0};
  const Vec3 cam_b = YawFrameToSE3(b) * r.camera_in_yaw_frame;
  double widest = 0;
  for (const Pose4& p : SampleCollectionPoses(r, b, 500, 3, s)) {
    const Vec3 cam = YawFrameToSE3(p) * r.camera_in_yaw_frame;
    const double h = cam.z() - r.view_surface_z;
    const double radius = std::hypot(cam.x() - cam_b.x(), cam.y() - cam_b.y());
    EXPECT_LE(radius, h * r.tan_half_fovy * s.far_view_fraction + 1e-9);
    widest = std::max(widest, radius / (h * r.tan_half_fovy));
  }
  EXPECT_GT(widest, 0.6);  // they do spread over the view, not sit on its centre
}

TEST(CollectionPoses, NearPosesClusterAroundTheBottleneck) {
  PoseSampler s;
  s.near_fraction = 1;
  const Pose4 b{0.0, 0.0, 0.3, 0.0};
  double sum_sq = 0;
  const auto poses = SampleCollectionPoses(WideRegion(), b, 2000, 1, s);
  for (const Pose4& p : poses) sum_sq += (p.x - b.x) * (p.x - b.x);
  EXPECT_NEAR(std::sqrt(sum_sq / poses.size()), s.near_sigma_xy, 0.004);
}

// A driver that states how far it turns the hand (a Franka's last joint) gets no pose it would
// refuse: every yaw, near and far, within the stated turn of the bottleneck's, even across the
// wrap at +-pi; a driver that states nothing keeps the full circle.
TEST(CollectionPoses, AStatedYawTurnBoundsEveryYawAndNoneKeepsTheCircle) {
  const SamplingRegion r = WideRegion();
  const Pose4 b{0.1, 0.0, 0.25, 2.9};  // near +pi: the bound must hold across the wrap
  RobotInfo franka;
  franka.driver = "franka";
  franka.max_yaw_turn = 0.5;
  const PoseSampler limited = LimitToRobot({}, franka);
  EXPECT_EQ(limited.max_yaw_turn, 0.5);
  EXPECT_EQ(limited.far_yaw_range, 0.5);
  EXPECT_EQ(limited.near_sigma_theta, PoseSampler{}.near_sigma_theta);  // 0.35 <= 0.5: kept
  double widest = 0;
  for (double near_fraction : {0.0, 0.5, 1.0}) {
    PoseSampler s = limited;
    s.near_fraction = near_fraction;
    for (const Pose4& p : SampleCollectionPoses(r, b, 4000, 11, s)) {
      const double turn = std::abs(WrapAngle(p.theta - b.theta));
      EXPECT_LE(turn, 0.5 + 1e-12) << "near_fraction " << near_fraction << ", yaw " << p.theta;
      widest = std::max(widest, turn);
    }
  }
  EXPECT_GT(widest, 0.49);  // the draws do reach the bound, not sit well inside it

  // Not stated (0): the sampler is unchanged, the far yaws cover the circle both ways.
  const PoseSampler full = LimitToRobot({}, RobotInfo{});
  EXPECT_EQ(full.max_yaw_turn, 0);
  EXPECT_EQ(full.far_yaw_range, PoseSampler{}.far_yaw_range);
  PoseSampler far = full;
  far.near_fraction = 0;
  double lo = 0, hi = 0;
  for (const Pose4& p : SampleCollectionPoses(r, b, 4000, 11, far)) {
    lo = std::min(lo, WrapAngle(p.theta - b.theta));
    hi = std::max(hi, WrapAngle(p.theta - b.theta));
  }
  EXPECT_LT(lo, -3.0);
  EXPECT_GT(hi, 3.0);
  // ... and draws exactly what it drew before the bound existed (same seed, same poses).
  const auto unbounded = SampleCollectionPoses(r, b, 300, 5, PoseSampler{});
  const auto via_info = SampleCollectionPoses(r, b, 300, 5, LimitToRobot({}, RobotInfo{}));
  for (size_t i = 0; i < unbounded.size(); ++i) EXPECT_EQ(unbounded[i].theta, via_info[i].theta);
}

TEST(CollectionPoses, AStatedTurnTightensButNeverWidensTheSampler) {
  RobotInfo info;
  info.max_yaw_turn = 0.2;  // below the near spread: the spread follows
  PoseSampler s;
  s.far_yaw_range = 0.1;  // already narrower: kept
  const PoseSampler limited = LimitToRobot(s, info);
  EXPECT_EQ(limited.far_yaw_range, 0.1);
  EXPECT_EQ(limited.near_sigma_theta, 0.2);
  EXPECT_EQ(limited.max_yaw_turn, 0.2);
  s = {};
  s.max_yaw_turn = 0.1;  // the caller's own bound is tighter than the driver's: kept
  EXPECT_EQ(LimitToRobot(s, info).max_yaw_turn, 0.1);
  // A bound set on the sampler alone (no LimitToRobot) holds too, whatever its spreads.
  s = {};
  s.max_yaw_turn = 0.05;
  s.near_sigma_theta = 10;
  const Pose4 b{0, 0, 0.3, -3.1};
  for (const Pose4& p : SampleCollectionPoses(WideRegion(), b, 2000, 2, s))
    EXPECT_LE(std::abs(WrapAngle(p.theta - b.theta)), 0.05 + 1e-12);
}

TEST(CollectionPoses, ABadStatedTurnNamesTheDriverAndTheField) {
  RobotInfo info;
  info.driver = "my_arm";
  for (double bad :
       {-0.1, std::numeric_limits<double>::quiet_NaN(), std::numeric_limits<double>::infinity()}) {
    info.max_yaw_turn = bad;
    try {
      LimitToRobot({}, info);
      ADD_FAILURE() << bad << " was accepted";
    } catch (const std::invalid_argument& e) {
      EXPECT_NE(std::string(e.what()).find("my_arm"), std::string::npos) << e.what();
      EXPECT_NE(std::string(e.what()).find("max_yaw_turn"), std::string::npos) << e.what();
    }
  }
  PoseSampler s;
  s.max_yaw_turn = -1;
  EXPECT_THROW(SampleCollectionPoses(WideRegion(), {0, 0, 0.3, 0}, 1, 0, s), std::invalid_argument);
}

TEST(CollectionPoses, BadRegionsAndSamplersNameTheField) {
  const Pose4 b{0, 0, 0.3, 0};
  auto expect_field = [&](SamplingRegion r, PoseSampler s, const std::string& field) {
    try {
      SampleCollectionPoses(r, b, 10, 0, s);
      FAIL() << "expected an error naming " << field;
    } catch (const std::invalid_argument& e) {
      EXPECT_NE(std::string(e.what()).find(field), std::string::npos) << e.what();
    }
  };
  SamplingRegion r = WideRegion();
  r.x_max = r.x_min;
  expect_field(r, {}, "x_max");
  r = WideRegion();
  r.tan_half_fovy = 0;
  expect_field(r, {}, "tan_half_fovy");
  r = WideRegion();
  r.z_max = 0.1;  // below the bottleneck's lowest sampling height
  expect_field(r, {}, "nothing to sample");
  PoseSampler s;
  s.far_view_fraction = 1.5;
  expect_field(WideRegion(), s, "far_view_fraction");
  EXPECT_THROW(SampleCollectionPoses(WideRegion(), b, -1, 0, {}), std::invalid_argument);
}

}  // namespace
}  // namespace rarbot
