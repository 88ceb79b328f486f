#include "rarbot/collection_poses.h"

#include <gtest/gtest.h>

#include <cmath>
#include <stdexcept>
#include <string>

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
