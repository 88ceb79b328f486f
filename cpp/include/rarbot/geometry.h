// Core geometry for retrieval, alignment and replay.
//
// Conventions (used everywhere in rarbot, C++ and Python):
// - World frame W: z up, the table top is the plane z = table height.
// - SE(3) poses are Eigen::Isometry3d, T_WE maps end-effector coordinates to world coordinates.
// - The paper's 4-DoF pose (x, y, z, theta_z) of the end-effector lives in the "yaw frame" Y of
//   the end-effector: origin at the end-effector, z parallel to world z, rotated by theta about z.
//   The physical gripper (and its wrist camera) points down: T_WE = T_WY * kGripperDown, where
//   kGripperDown is a rotation by pi about x. All 4-DoF displacements d^E (alignment labels and
//   network outputs) are expressed in Y: d^E = (R_z(theta_p)^T (b_xyz - p_xyz), wrap(theta_b -
//   theta_p)).
// - A twist (v, w) is expressed in the physical end-effector frame E (what a replayed
//   demonstration streams), and integrated by the exact SE(3) exponential map.
#pragma once

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <string>

namespace rarbot {

using Vec3 = Eigen::Vector3d;
using Vec6 = Eigen::Matrix<double, 6, 1>;
using SE3 = Eigen::Isometry3d;

// Wraps an angle to [-pi, pi). Exact (IEEE remainder); +pi maps to -pi; NaN/inf give NaN.
double WrapAngle(double angle);

// Rotation by theta about z.
Eigen::Matrix3d Rz(double theta);
// The skew-symmetric matrix [w]x with [w]x u = w x u.
Eigen::Matrix3d Hat(const Vec3& w);

// The paper's 4-DoF pose (world frame) or 4-DoF displacement (yaw frame), metres and radians.
struct Pose4 {
  double x = 0, y = 0, z = 0, theta = 0;

  Eigen::Vector4d ToVector() const { return {x, y, z, theta}; }
  static Pose4 FromVector(const Eigen::Vector4d& v) { return {v[0], v[1], v[2], v[3]}; }
  Vec3 Translation() const { return {x, y, z}; }
  bool operator==(const Pose4&) const = default;
};

// True when all four fields are finite.
bool IsFinite(const Pose4& pose);
// "Pose4(x=0.1, y=0.2, z=0.3, theta=0.4)" with round-trip precision (used by Python repr).
std::string ToString(const Pose4& pose);

// An end-effector-frame twist: linear velocity v (m/s) then angular velocity w (rad/s).
struct Twist {
  Vec3 v = Vec3::Zero();
  Vec3 w = Vec3::Zero();
  Vec6 ToVector() const;
  static Twist FromVector(const Vec6& v);
};

// Rotation by pi about x: the downward-pointing gripper relative to its yaw frame.
SE3 GripperDown();

// 4-DoF world pose -> SE(3) pose of the yaw frame (no gripper-down flip).
SE3 YawFrameToSE3(const Pose4& pose);
// SE(3) yaw-frame pose -> 4-DoF pose (yaw of the projected x axis; roll/pitch dropped).
Pose4 YawFrameFromSE3(const SE3& T_WY);
// 4-DoF world pose -> SE(3) pose of the physical end-effector, T_WE = T_WY * GripperDown().
SE3 EndEffectorToSE3(const Pose4& pose);
// SE(3) end-effector pose -> 4-DoF pose (yaw of the projected gripper x axis; roll/pitch dropped).
Pose4 EndEffectorFromSE3(const SE3& T_WE);

// Algorithm 1: d^E, the displacement in the yaw frame of p that brings p to b.
Pose4 DisplacementInEndEffector(const Pose4& p_world, const Pose4& b_world);
// Inverse of the above: the world pose reached by applying displacement d (yaw frame of p) to p.
Pose4 ApplyDisplacement(const Pose4& p_world, const Pose4& d_ee);

// Exact SE(3) exponential / logarithm of a twist xi = (v, w) (already multiplied by dt).
SE3 ExpSE3(const Vec6& xi);
Vec6 LogSE3(const SE3& T);

// Integrates a constant end-effector-frame twist over dt: T_WE(t + dt) = T_WE(t) * exp(dt * xi).
SE3 IntegrateTwist(const SE3& T_WE, const Twist& twist, double dt);
// The constant end-effector-frame twist that moves `from` to `to` in dt seconds (dt > 0):
// IntegrateTwist(from, TwistBetween(from, to, dt), dt) == to. Recording a demonstration uses it.
Twist TwistBetween(const SE3& from, const SE3& to, double dt);

}  // namespace rarbot
