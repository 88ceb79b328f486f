#include "rarbot/collection_poses.h"

#include <algorithm>
#include <cmath>
#include <stdexcept>
#include <string>

#include "rarbot/random.h"
#include "rarbot/robot.h"  // RobotInfo's fields only: no link dependency on rarbot_robot

namespace rarbot {
namespace {

void Require(bool ok, const std::string& field, const std::string& expected, double got) {
  if (!ok)
    throw std::invalid_argument("collection poses: " + field + ": expected " + expected + ", got " +
                                std::to_string(got));
}

}  // namespace

void ValidateSampling(const SamplingRegion& r, const PoseSampler& s) {
  Require(std::isfinite(r.x_min) && std::isfinite(r.x_max) && r.x_max > r.x_min, "x_max",
          "a finite value > x_min = " + std::to_string(r.x_min), r.x_max);
  Require(std::isfinite(r.y_min) && std::isfinite(r.y_max) && r.y_max > r.y_min, "y_max",
          "a finite value > y_min = " + std::to_string(r.y_min), r.y_max);
  Require(std::isfinite(r.z_max), "z_max", "a finite height", r.z_max);
  Require(r.camera_in_yaw_frame.allFinite(), "camera_in_yaw_frame", "finite values", 0);
  Require(std::isfinite(r.tan_half_fovy) && r.tan_half_fovy > 0, "tan_half_fovy", "> 0",
          r.tan_half_fovy);
  Require(std::isfinite(r.view_surface_z), "view_surface_z", "a finite height", r.view_surface_z);
  Require(s.near_fraction >= 0 && s.near_fraction <= 1, "near_fraction", "in [0, 1]",
          s.near_fraction);
  Require(s.far_view_fraction > 0 && s.far_view_fraction <= 1, "far_view_fraction", "in (0, 1]",
          s.far_view_fraction);
  Require(s.near_sigma_xy >= 0 && s.near_sigma_z >= 0 && s.near_sigma_theta >= 0, "near_sigma_*",
          ">= 0", std::min({s.near_sigma_xy, s.near_sigma_z, s.near_sigma_theta}));
  Require(std::isfinite(s.far_yaw_range) && s.far_yaw_range >= 0, "far_yaw_range", ">= 0 rad",
          s.far_yaw_range);
  Require(std::isfinite(s.max_yaw_turn) && s.max_yaw_turn >= 0, "max_yaw_turn",
          ">= 0 rad (0: no bound)", s.max_yaw_turn);
}

PoseSampler LimitToRobot(PoseSampler s, const RobotInfo& info) {
  const double turn = info.max_yaw_turn;
  if (!std::isfinite(turn) || turn < 0)
    throw std::invalid_argument("collection poses: driver '" + info.driver +
                                "': RobotInfo.max_yaw_turn: expected >= 0 rad (0: not stated), "
                                "got " +
                                std::to_string(turn));
  if (turn == 0) return s;
  s.max_yaw_turn = s.max_yaw_turn > 0 ? std::min(s.max_yaw_turn, turn) : turn;
  s.far_yaw_range = std::min(s.far_yaw_range, s.max_yaw_turn);
  // The sampler caps the near spread too; set here, the settings say what is drawn.
  s.near_sigma_theta = std::min(s.near_sigma_theta, s.max_yaw_turn);
  return s;
}

std::vector<Pose4> SampleCollectionPoses(const SamplingRegion& region, const Pose4& b, int count,
                                         std::uint64_t seed, const PoseSampler& s) {
  if (count < 0) throw std::invalid_argument("SamplePoses: count must be >= 0");
  ValidateSampling(region, s);
  Rng rng(HashCombine(seed, "collection-poses"));
  const double z_lo = b.z + s.min_height_above_bottleneck, z_hi = region.z_max;
  if (!(z_hi > z_lo))
    throw std::invalid_argument(
        "SamplePoses: max_height is below the bottleneck height; nothing to sample (z from " +
        std::to_string(z_lo) + " to " + std::to_string(z_hi) + " m)");
  // Far poses keep the bottleneck's view centre (the surface point under the wrist camera at
  // b^W) inside the camera's field of view: a pose from which the object is out of sight carries
  // no information about the way back to b^W; it only adds label noise to alignment and
  // distractors to retrieval. The test protocol's start pose (70 cm above the table centre, which
  // sees the whole table) is inside this region.
  const Vec3 cam_b = YawFrameToSE3(b) * region.camera_in_yaw_frame;
  // The yaw bound (0: none): far yaws uniform within it, near ones a Gaussian truncated to it
  // (redrawn past it; its spread at most the bound, so that >= 68 % of the draws are kept).
  // Without a bound each pose makes the draws it always made: unbounded samples are unchanged.
  const double yaw_bound = s.max_yaw_turn;
  const double far_yaw = yaw_bound > 0 ? std::min(s.far_yaw_range, yaw_bound) : s.far_yaw_range;
  const double sigma_yaw =
      yaw_bound > 0 ? std::min(s.near_sigma_theta, yaw_bound) : s.near_sigma_theta;
  auto near_yaw_offset = [&] {
    double d = sigma_yaw * rng.Gaussian();
    while (yaw_bound > 0 && std::abs(d) > yaw_bound) d = sigma_yaw * rng.Gaussian();
    return d;
  };
  std::vector<Pose4> out;
  out.reserve(count);
  for (int i = 0; i < count; ++i) {
    Pose4 p;
    if (rng.Uniform(0, 1) < s.near_fraction) {
      p = {b.x + s.near_sigma_xy * rng.Gaussian(), b.y + s.near_sigma_xy * rng.Gaussian(),
           b.z + s.near_sigma_z * rng.Gaussian(), WrapAngle(b.theta + near_yaw_offset())};
    } else {
      const double z = rng.Uniform(z_lo, z_hi);
      const double yaw = WrapAngle(b.theta + rng.Uniform(-far_yaw, far_yaw));
      const Vec3 off = YawFrameToSE3({0, 0, 0, yaw}).linear() * region.camera_in_yaw_frame;
      // Camera height above the viewed surface: where the view is narrowest.
      const double h = std::max(z + off.z() - region.view_surface_z, 0.02);
      const double r =
          h * region.tan_half_fovy * s.far_view_fraction * std::sqrt(rng.Uniform(0, 1));
      const double phi = rng.Uniform(-M_PI, M_PI);
      p = {cam_b.x() + r * std::cos(phi) - off.x(), cam_b.y() + r * std::sin(phi) - off.y(), z,
           yaw};
    }
    p.x = std::clamp(p.x, region.x_min, region.x_max);
    p.y = std::clamp(p.y, region.y_min, region.y_max);
    p.z = std::clamp(p.z, z_lo, z_hi);
    out.push_back(p);
  }
  return out;
}

}  // namespace rarbot
