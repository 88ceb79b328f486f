// Where Algorithm 1 sends the wrist camera: the poses visited around a bottleneck b^W, for the
// simulator's kinematic collection and for collection by real motion on any robot alike.
#pragma once

#include <cstdint>
#include <vector>

#include "rarbot/geometry.h"

namespace rarbot {

struct RobotInfo;  // rarbot/robot.h

// Distribution of the visited poses: a mixture of a Gaussian around b^W (denser near the
// bottleneck) and a uniform region covering every start pose of the test protocol (the table
// area, up to max_height above the viewed surface, any yaw) from which b^W stays in view.
struct PoseSampler {
  double near_fraction = 0.5;                  // share of poses drawn around b^W
  double near_sigma_xy = 0.04;                 // m
  double near_sigma_z = 0.04;                  // m
  double near_sigma_theta = 0.35;              // rad
  double far_yaw_range = 3.14159;              // rad, uniform in [-range, range] around b^W's yaw
  double min_height_above_bottleneck = -0.05;  // m: lowest E origin relative to b^W
  double max_height = 0.70;                    // m above the table (the protocol's start height)
  double table_margin = 0.0;                   // m inside the table edge
  // Far poses put b^W's view centre within this fraction of the half field of view (so the
  // object is in sight); 1 = anywhere in the inscribed circle of the image.
  double far_view_fraction = 0.8;
  // rad: no pose's yaw further than this from b^W's (0: no bound). Far yaws are drawn within
  // min(far_yaw_range, max_yaw_turn), near ones (a Gaussian) redrawn until within it.
  double max_yaw_turn = 0;
};

// The space the poses are drawn in, from the robot's side: the box the end-effector may visit
// and the camera geometry that keeps b^W in view. The simulator fills it from its world; a real
// arm from its driver's Info (workspace box, camera model) and the bottleneck's own depth image.
struct SamplingRegion {
  double x_min = 0, x_max = 0, y_min = 0, y_max = 0;  // end-effector origin, world frame (m)
  double z_max = 0;                                   // highest end-effector origin (m)
  Vec3 camera_in_yaw_frame = Vec3::Zero();            // optical centre with E at the origin, yaw 0
  double tan_half_fovy = 0.38;                        // tan(vertical field of view / 2)
  // Height (world z) of the surface the camera looks at; the far poses' view radius is the
  // camera's height above it times tan_half_fovy.
  double view_surface_z = 0;
};

// Throws std::invalid_argument naming the field unless the region is a non-empty box with a
// positive field of view, and the sampler's fractions are in range.
void ValidateSampling(const SamplingRegion& region, const PoseSampler& sampler);

// The sampler within the driver's reach: when `info` states max_yaw_turn (> 0), max_yaw_turn,
// far_yaw_range and near_sigma_theta become at most it (an arm whose last joint cannot turn the
// hand over the circle would refuse the poses beyond it, and collection would skip them); 0
// returns `sampler` unchanged. Throws std::invalid_argument naming the driver and the field when
// info.max_yaw_turn is negative or not finite.
PoseSampler LimitToRobot(PoseSampler sampler, const RobotInfo& info);

// Draws `count` poses for bottleneck b (deterministic from seed), inside the region: z in
// [b.z + min_height_above_bottleneck, z_max]. Throws std::invalid_argument when that range is
// empty or count < 0.
std::vector<Pose4> SampleCollectionPoses(const SamplingRegion& region, const Pose4& bottleneck,
                                         int count, std::uint64_t seed,
                                         const PoseSampler& sampler = {});

}  // namespace rarbot
