// Core geometry: angle wrapping, the paper's 4-DoF poses and displacements, and the exact
// SE(3) exponential / logarithm used to replay end-effector twists.
//
// The SE(3) maps use the closed forms (Rodrigues for rotation, the left Jacobian V for
// translation). Each coefficient switches to its Taylor series below kSmallAngle, where the
// closed form loses digits to cancellation; the series are truncated where the next term is
// under 1e-20, so both branches agree to machine precision at the switch.
#include "rarbot/geometry.h"

#include <charconv>
#include <cmath>
#include <numbers>

namespace rarbot {
namespace {

constexpr double kPi = std::numbers::pi;
constexpr double kTwoPi = 2.0 * std::numbers::pi;
constexpr double kSmallAngle = 0.1;

// A = sin(t)/t, B = (1 - cos t)/t^2, C = (t - sin t)/t^3 for the rotation angle t.
struct ExpCoefficients {
  double a, b, c;
};

ExpCoefficients ExpCoefficientsOf(double t) {
  const double t2 = t * t;
  if (t < kSmallAngle) {
    const double t4 = t2 * t2;
    const double t6 = t4 * t2;
    const double t8 = t4 * t4;
    return {1.0 - t2 / 6.0 + t4 / 120.0 - t6 / 5040.0 + t8 / 362880.0,
            0.5 - t2 / 24.0 + t4 / 720.0 - t6 / 40320.0 + t8 / 3628800.0,
            1.0 / 6.0 - t2 / 120.0 + t4 / 5040.0 - t6 / 362880.0 + t8 / 39916800.0};
  }
  const double s = std::sin(t);
  const double half_sinc = std::sin(0.5 * t) / (0.5 * t);
  // B via the half-angle form: (1 - cos t)/t^2 = 0.5 * (sin(t/2)/(t/2))^2, no cancellation.
  return {s / t, 0.5 * half_sinc * half_sinc, (t - s) / (t2 * t)};
}

// D in V^-1 = I - W/2 + D W^2: D = (1 - (t/2) cot(t/2)) / t^2. Finite on [0, pi].
double InverseJacobianCoefficient(double t) {
  const double t2 = t * t;
  if (t < kSmallAngle) {
    const double t4 = t2 * t2;
    const double t6 = t4 * t2;
    return 1.0 / 12.0 + t2 / 720.0 + t4 / 30240.0 + t6 / 1209600.0;
  }
  const double half = 0.5 * t;
  return (1.0 - half * std::cos(half) / std::sin(half)) / t2;
}

// log of a rotation matrix as a rotation vector with angle in [0, pi]. Goes through the unit
// quaternion (Eigen uses Shepperd's method), so it is accurate near 0 and near pi, where
// acos((trace - 1) / 2) and the skew part both lose precision.
Vec3 LogSO3(const Eigen::Matrix3d& R) {
  Eigen::Quaterniond q(R);
  q.normalize();
  if (q.w() < 0) q.coeffs() = -q.coeffs();  // the short way round: angle in [0, pi]
  const Vec3 u = q.vec();
  const double n = u.norm();
  const double w = q.w();
  double angle_over_n;  // t / |sin(t/2)| with t = 2 atan2(n, w)
  if (n < 1e-4 * w) {
    // 2 atan(x)/x with x = n/w, by its series (x < 1e-4: next term x^6/7 < 1e-24).
    const double x2 = (n / w) * (n / w);
    angle_over_n = (2.0 / w) * (1.0 - x2 / 3.0 + x2 * x2 / 5.0);
  } else {
    angle_over_n = 2.0 * std::atan2(n, w) / n;
  }
  return angle_over_n * u;
}

// Shortest decimal that reads back to the same double.
void AppendDouble(std::string& out, double value) {
  char buffer[32];
  const auto result = std::to_chars(buffer, buffer + sizeof(buffer), value);
  out.append(buffer, result.ptr);
}

}  // namespace

double WrapAngle(double angle) {
  // remainder() is exact and returns r in [-pi, pi] (pi being the double nearest pi, and 2 pi
  // exactly twice it); only +pi must move to the other end of the half-open interval.
  const double r = std::remainder(angle, kTwoPi);
  return r >= kPi ? r - kTwoPi : r;
}

Eigen::Matrix3d Rz(double theta) {
  const double c = std::cos(theta);
  const double s = std::sin(theta);
  Eigen::Matrix3d R;
  R << c, -s, 0, s, c, 0, 0, 0, 1;
  return R;
}

Eigen::Matrix3d Hat(const Vec3& w) {
  Eigen::Matrix3d W;
  W << 0, -w.z(), w.y(), w.z(), 0, -w.x(), -w.y(), w.x(), 0;
  return W;
}

bool IsFinite(const Pose4& pose) {
  return std::isfinite(pose.x) && std::isfinite(pose.y) && std::isfinite(pose.z) &&
         std::isfinite(pose.theta);
}

std::string ToString(const Pose4& pose) {
  std::string out = "Pose4(x=";
  AppendDouble(out, pose.x);
  out += ", y=";
  AppendDouble(out, pose.y);
  out += ", z=";
  AppendDouble(out, pose.z);
  out += ", theta=";
  AppendDouble(out, pose.theta);
  out += ")";
  return out;
}

Vec6 Twist::ToVector() const {
  Vec6 out;
  out << v, w;
  return out;
}

Twist Twist::FromVector(const Vec6& xi) { return {xi.head<3>(), xi.tail<3>()}; }

SE3 GripperDown() {
  SE3 T = SE3::Identity();
  T.linear() = Eigen::Vector3d(1.0, -1.0, -1.0).asDiagonal();
  return T;
}

SE3 YawFrameToSE3(const Pose4& pose) {
  SE3 T = SE3::Identity();
  T.linear() = Rz(pose.theta);
  T.translation() = pose.Translation();
  return T;
}

SE3 EndEffectorToSE3(const Pose4& pose) { return YawFrameToSE3(pose) * GripperDown(); }

Pose4 YawFrameFromSE3(const SE3& T_WY) {
  const Eigen::Matrix3d& R = T_WY.linear();
  double theta;
  if (std::hypot(R(0, 0), R(1, 0)) > 1e-9) {
    theta = std::atan2(R(1, 0), R(0, 0));  // yaw of the x axis projected on the table
  } else {
    theta = std::atan2(-R(0, 1), R(1, 1));  // x axis vertical: the y axis still has a yaw
  }
  const Vec3 p = T_WY.translation();
  return {p.x(), p.y(), p.z(), WrapAngle(theta)};
}

Pose4 EndEffectorFromSE3(const SE3& T_WE) {
  // GripperDown() is its own inverse (a half turn), so T_WY = T_WE * GripperDown().
  return YawFrameFromSE3(T_WE * GripperDown());
}

Pose4 DisplacementInEndEffector(const Pose4& p_world, const Pose4& b_world) {
  const double c = std::cos(p_world.theta);
  const double s = std::sin(p_world.theta);
  const double dx = b_world.x - p_world.x;
  const double dy = b_world.y - p_world.y;
  // R_z(theta_p)^T (b - p)
  return {c * dx + s * dy, -s * dx + c * dy, b_world.z - p_world.z,
          WrapAngle(b_world.theta - p_world.theta)};
}

Pose4 ApplyDisplacement(const Pose4& p_world, const Pose4& d_ee) {
  const double c = std::cos(p_world.theta);
  const double s = std::sin(p_world.theta);
  // p + R_z(theta_p) d
  return {p_world.x + c * d_ee.x - s * d_ee.y, p_world.y + s * d_ee.x + c * d_ee.y,
          p_world.z + d_ee.z, WrapAngle(p_world.theta + d_ee.theta)};
}

SE3 ExpSE3(const Vec6& xi) {
  const Vec3 v = xi.head<3>();
  const Vec3 w = xi.tail<3>();
  const double t = w.norm();
  const ExpCoefficients k = ExpCoefficientsOf(t);
  const Eigen::Matrix3d W = Hat(w);
  const Eigen::Matrix3d W2 = W * W;
  SE3 T = SE3::Identity();
  T.linear() = Eigen::Matrix3d::Identity() + k.a * W + k.b * W2;
  T.translation() = (Eigen::Matrix3d::Identity() + k.b * W + k.c * W2) * v;
  return T;
}

Vec6 LogSE3(const SE3& T) {
  const Vec3 w = LogSO3(T.linear());
  const double t = w.norm();
  const Eigen::Matrix3d W = Hat(w);
  const Eigen::Matrix3d V_inv =
      Eigen::Matrix3d::Identity() - 0.5 * W + InverseJacobianCoefficient(t) * (W * W);
  Vec6 xi;
  xi << V_inv * T.translation(), w;
  return xi;
}

SE3 IntegrateTwist(const SE3& T_WE, const Twist& twist, double dt) {
  return T_WE * ExpSE3(dt * twist.ToVector());
}

Twist TwistBetween(const SE3& from, const SE3& to, double dt) {
  return Twist::FromVector(LogSE3(from.inverse() * to) / dt);
}

}  // namespace rarbot
