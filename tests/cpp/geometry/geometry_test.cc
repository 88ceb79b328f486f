// Property tests for cpp/src/geometry/geometry.cc over many seeded random poses. Tolerances
// are near machine precision so that any formula slip (a sign, a transposed rotation, a
// Taylor coefficient) fails.
#include "rarbot/geometry.h"

#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <numbers>
#include <random>
#include <unsupported/Eigen/MatrixFunctions>
#include <vector>

namespace rarbot {
namespace {

constexpr double kPi = std::numbers::pi;
constexpr double kTol = 1e-9;
constexpr int kTrials = 2000;

class GeometryProperty : public ::testing::Test {
 protected:
  std::mt19937_64 rng{20240613};

  double Uniform(double lo, double hi) {
    return std::uniform_real_distribution<double>(lo, hi)(rng);
  }

  Pose4 RandomPose() {
    return {Uniform(-1.0, 1.0), Uniform(-1.0, 1.0), Uniform(0.0, 1.0), Uniform(-kPi, kPi)};
  }

  Vec3 RandomUnit() {
    std::normal_distribution<double> n;
    Vec3 u(n(rng), n(rng), n(rng));
    return u.normalized();
  }

  // Rotation angles spread over (0, pi], with extra mass near 0 and near pi where closed forms
  // are fragile.
  double RandomAngle() {
    switch (std::uniform_int_distribution<int>(0, 3)(rng)) {
      case 0:
        return std::pow(10.0, Uniform(-12.0, -1.0));
      case 1:
        return kPi - std::pow(10.0, Uniform(-10.0, -1.0));
      default:
        return Uniform(0.0, kPi);
    }
  }

  SE3 RandomSE3() {
    SE3 T = SE3::Identity();
    T.linear() = Eigen::AngleAxisd(RandomAngle(), RandomUnit()).toRotationMatrix();
    T.translation() = Vec3(Uniform(-2, 2), Uniform(-2, 2), Uniform(-2, 2));
    return T;
  }
};

double MaxAbs(const SE3& a, const SE3& b) {
  return (a.matrix() - b.matrix()).cwiseAbs().maxCoeff();
}

// Independent reference for ExpSE3: the 4x4 matrix exponential (Pade approximant with
// scaling and squaring) of the se(3) element [[w]x v; 0 0].
SE3 ReferenceExp(const Vec6& xi) {
  Eigen::Matrix4d X = Eigen::Matrix4d::Zero();
  X.topLeftCorner<3, 3>() = Hat(xi.tail<3>());
  X.topRightCorner<3, 1>() = xi.head<3>();
  SE3 T;
  T.matrix() = X.exp();
  return T;
}

double AngleDistance(double a, double b) { return std::abs(WrapAngle(a - b)); }

void ExpectPoseNear(const Pose4& actual, const Pose4& expected, double tol) {
  EXPECT_NEAR(actual.x, expected.x, tol);
  EXPECT_NEAR(actual.y, expected.y, tol);
  EXPECT_NEAR(actual.z, expected.z, tol);
  EXPECT_LE(AngleDistance(actual.theta, expected.theta), tol)
      << ToString(actual) << " vs " << ToString(expected);
}

TEST(WrapAngle, EdgeCases) {
  EXPECT_EQ(WrapAngle(0.0), 0.0);
  EXPECT_EQ(WrapAngle(kPi), -kPi);  // half-open interval: +pi belongs to the other end
  EXPECT_EQ(WrapAngle(-kPi), -kPi);
  EXPECT_EQ(WrapAngle(3 * kPi), -kPi);
  EXPECT_EQ(WrapAngle(-3 * kPi), -kPi);
  EXPECT_NEAR(WrapAngle(2 * kPi), 0.0, 1e-15);
  EXPECT_NEAR(WrapAngle(kPi + 0.1), -kPi + 0.1, 1e-15);
  EXPECT_NEAR(WrapAngle(-kPi - 0.1), kPi - 0.1, 1e-15);
  EXPECT_NEAR(WrapAngle(1e6), std::remainder(1e6, 2 * kPi), 0.0);
  EXPECT_LT(WrapAngle(std::nextafter(kPi, 0.0)), kPi);
  EXPECT_GE(WrapAngle(std::nextafter(-kPi, -4.0)), -kPi);
  EXPECT_TRUE(std::isnan(WrapAngle(std::numeric_limits<double>::quiet_NaN())));
  EXPECT_TRUE(std::isnan(WrapAngle(std::numeric_limits<double>::infinity())));
}

TEST_F(GeometryProperty, WrapAngleStaysInHalfOpenRangeAndPreservesDirection) {
  for (int i = 0; i < kTrials; ++i) {
    const double a = Uniform(-100.0, 100.0);
    const double w = WrapAngle(a);
    ASSERT_GE(w, -kPi);
    ASSERT_LT(w, kPi);
    ASSERT_NEAR(std::cos(w), std::cos(a), 1e-12);
    ASSERT_NEAR(std::sin(w), std::sin(a), 1e-12);
  }
}

TEST(Rz, MatchesEigenAngleAxis) {
  for (double t : {-3.0, -0.5, 0.0, 0.7, 2.9}) {
    const Eigen::Matrix3d expected = Eigen::AngleAxisd(t, Vec3::UnitZ()).toRotationMatrix();
    EXPECT_LT((Rz(t) - expected).cwiseAbs().maxCoeff(), 1e-15);
  }
}

TEST(Hat, IsTheCrossProduct) {
  const Vec3 w(0.3, -1.2, 2.5), u(-0.7, 0.4, 1.1);
  EXPECT_LT((Hat(w) * u - w.cross(u)).norm(), 1e-15);
}

TEST(GripperDown, PointsTheToolZAxisDown) {
  const SE3 T = EndEffectorToSE3({0.1, 0.2, 0.3, 0.0});
  EXPECT_LT((T.linear().col(2) - Vec3(0, 0, -1)).norm(), 1e-15);
  EXPECT_LT((T.linear().col(0) - Vec3(1, 0, 0)).norm(), 1e-15);
  EXPECT_LT(MaxAbs(GripperDown() * GripperDown(), SE3::Identity()), 1e-15);
}

TEST(Pose4, ToStringRoundTripsDigits) {
  EXPECT_EQ(ToString({0.1, -2.0, 0.0, 3.5}), "Pose4(x=0.1, y=-2, z=0, theta=3.5)");
  EXPECT_TRUE(IsFinite({0, 0, 0, 0}));
  EXPECT_FALSE(IsFinite({0, std::numeric_limits<double>::quiet_NaN(), 0, 0}));
  EXPECT_FALSE(IsFinite({0, 0, 0, std::numeric_limits<double>::infinity()}));
}

TEST(Twist, VectorRoundTrip) {
  Vec6 xi;
  xi << 1, 2, 3, 4, 5, 6;
  const Twist t = Twist::FromVector(xi);
  EXPECT_EQ(t.v, Vec3(1, 2, 3));
  EXPECT_EQ(t.w, Vec3(4, 5, 6));
  EXPECT_EQ(t.ToVector(), xi);
}

TEST_F(GeometryProperty, EndEffectorFromSE3InvertsEndEffectorToSE3) {
  for (int i = 0; i < kTrials; ++i) {
    const Pose4 p = RandomPose();
    ExpectPoseNear(EndEffectorFromSE3(EndEffectorToSE3(p)), p, kTol);
    ExpectPoseNear(YawFrameFromSE3(YawFrameToSE3(p)), p, kTol);
    if (HasFailure()) return;
  }
}

TEST_F(GeometryProperty, EndEffectorFromSE3DropsRollAndPitchOnly) {
  // A small tilt about the gripper's own x axis leaves the projected x axis (the yaw) alone.
  for (int i = 0; i < 200; ++i) {
    const Pose4 p = RandomPose();
    SE3 T = EndEffectorToSE3(p);
    T.linear() =
        T.linear() * Eigen::AngleAxisd(Uniform(-0.5, 0.5), Vec3::UnitX()).toRotationMatrix();
    ExpectPoseNear(EndEffectorFromSE3(T), p, kTol);
  }
}

TEST_F(GeometryProperty, DisplacementThenApplyReachesTarget) {
  for (int i = 0; i < kTrials; ++i) {
    const Pose4 p = RandomPose();
    const Pose4 b = RandomPose();
    const Pose4 d = DisplacementInEndEffector(p, b);
    ExpectPoseNear(ApplyDisplacement(p, d), b, kTol);
    ASSERT_GE(d.theta, -kPi);
    ASSERT_LT(d.theta, kPi);
    // The translation is in the yaw frame: its length is frame-independent.
    ASSERT_NEAR(d.Translation().norm(), (b.Translation() - p.Translation()).norm(), 1e-12);
    // And it matches the SE(3) form: T_WY(p)^-1 * b.
    const Vec3 d_se3 = YawFrameToSE3(p).inverse() * b.Translation();
    ASSERT_LT((d.Translation() - d_se3).norm(), 1e-12);
    if (HasFailure()) return;
  }
}

TEST_F(GeometryProperty, DisplacementOfPoseToItselfIsZero) {
  for (int i = 0; i < kTrials; ++i) {
    const Pose4 p = RandomPose();
    const Pose4 d = DisplacementInEndEffector(p, p);
    ASSERT_EQ(d.x, 0.0);
    ASSERT_EQ(d.y, 0.0);
    ASSERT_EQ(d.z, 0.0);
    ASSERT_EQ(d.theta, 0.0);
  }
}

TEST(Displacement, WorkedExample) {
  // p at the origin facing +y (theta = pi/2); b one metre along world +y is straight ahead,
  // i.e. +x in p's yaw frame; b's yaw of -pi/2 + tiny is a half turn away.
  const Pose4 d = DisplacementInEndEffector({0, 0, 0.5, kPi / 2}, {0, 1, 0.4, -kPi / 2 + 1e-3});
  EXPECT_NEAR(d.x, 1.0, 1e-15);
  EXPECT_NEAR(d.y, 0.0, 1e-15);
  EXPECT_NEAR(d.z, -0.1, 1e-15);
  EXPECT_NEAR(d.theta, -kPi + 1e-3, 1e-12);  // wrapped: -pi + 1e-3, not pi + 1e-3
}

TEST_F(GeometryProperty, ComposeInvertRoundTrips) {
  for (int i = 0; i < kTrials; ++i) {
    const SE3 A = RandomSE3();
    const SE3 B = RandomSE3();
    ASSERT_LT(MaxAbs(A * A.inverse(), SE3::Identity()), 1e-12);
    ASSERT_LT(MaxAbs((A * B).inverse(), B.inverse() * A.inverse()), 1e-12);
    ASSERT_LT(MaxAbs(A.inverse() * (A * B), B), 1e-12);
  }
}

TEST_F(GeometryProperty, ExpOfLogIsIdentity) {
  for (int i = 0; i < kTrials; ++i) {
    const SE3 T = RandomSE3();
    const Vec6 xi = LogSE3(T);
    ASSERT_LE(xi.tail<3>().norm(), kPi + 1e-12);
    ASSERT_LT(MaxAbs(ExpSE3(xi), T), kTol) << "angle " << xi.tail<3>().norm();
  }
}

TEST_F(GeometryProperty, ExpMatchesMatrixExponential) {
  for (int i = 0; i < kTrials; ++i) {
    Vec6 xi;
    xi << Vec3(Uniform(-2, 2), Uniform(-2, 2), Uniform(-2, 2)), RandomAngle() * RandomUnit();
    ASSERT_LT(MaxAbs(ExpSE3(xi), ReferenceExp(xi)), 1e-12) << xi.transpose();
  }
}

TEST_F(GeometryProperty, LogOfExpIsIdentityInsideInjectivityRadius) {
  for (int i = 0; i < kTrials; ++i) {
    Vec6 xi;
    xi << Vec3(Uniform(-2, 2), Uniform(-2, 2), Uniform(-2, 2)),
        std::min(RandomAngle(), kPi - 1e-6) * RandomUnit();
    const Vec6 back = LogSE3(ExpSE3(xi));
    ASSERT_LT((back - xi).cwiseAbs().maxCoeff(), 1e-8) << xi.transpose() << "\n"
                                                       << back.transpose();
  }
}

TEST(ExpSE3, MatchesEigenRotationAndKnownTranslation) {
  // Rotation part is Rodrigues; translation of a screw motion about z with pitch: a quarter
  // turn about z with v = (1, 0, 0) moves the origin along the arc to (2/pi, 2/pi, 0)... scaled.
  Vec6 xi;
  xi << 1.0, 0.0, 0.5, 0.0, 0.0, kPi / 2;
  const SE3 T = ExpSE3(xi);
  EXPECT_LT((T.linear() - Rz(kPi / 2)).cwiseAbs().maxCoeff(), 1e-15);
  // integral_0^1 Rz(s pi/2) (1,0,0.5) ds = (sin(pi/2)/(pi/2), (1 - cos(pi/2))/(pi/2), 0.5).
  EXPECT_LT((T.translation() - Vec3(2 / kPi, 2 / kPi, 0.5)).norm(), 1e-15);
}

TEST(ExpSE3, SmallAngleBranchesAreContinuous) {
  // Both sides of the Taylor switch (0.1 rad) and the tiny-angle limit agree with Eigen.
  const Vec3 axis = Vec3(0.3, -0.5, 0.8).normalized();
  for (double t : {0.0, 1e-15, 1e-9, 1e-5, 0.0999999999, 0.1, 0.1000000001, 1.0, kPi - 1e-9, kPi}) {
    Vec6 xi;
    xi << 0.4, -0.2, 0.9, t * axis;
    const SE3 T = ExpSE3(xi);
    const Eigen::Matrix3d R = Eigen::AngleAxisd(t, axis).toRotationMatrix();
    EXPECT_LT((T.linear() - R).cwiseAbs().maxCoeff(), 1e-15) << t;
    EXPECT_LT(MaxAbs(T, ReferenceExp(xi)), 1e-14) << t;
    EXPECT_LT(MaxAbs(ExpSE3(LogSE3(T)), T), 1e-14) << t;
  }
}

TEST(LogSE3, NearPiAndIdentity) {
  EXPECT_EQ(LogSE3(SE3::Identity()), Vec6::Zero());
  for (double eps : {0.0, 1e-14, 1e-10, 1e-6}) {
    SE3 T = SE3::Identity();
    T.linear() = Eigen::AngleAxisd(kPi - eps, Vec3(1, 2, 3).normalized()).toRotationMatrix();
    T.translation() = Vec3(0.5, -0.3, 0.2);
    const Vec6 xi = LogSE3(T);
    EXPECT_NEAR(xi.tail<3>().norm(), kPi - eps, 1e-9) << eps;
    EXPECT_LT(MaxAbs(ExpSE3(xi), T), 1e-12) << eps;
  }
}

TEST_F(GeometryProperty, ConstantTwistInManySmallStepsEqualsClosedForm) {
  for (int trial = 0; trial < 50; ++trial) {
    const SE3 start = RandomSE3();
    const Twist twist{Vec3(Uniform(-0.5, 0.5), Uniform(-0.5, 0.5), Uniform(-0.5, 0.5)),
                      Uniform(0.0, 2.0) * RandomUnit()};
    constexpr int kSteps = 1000;
    const double duration = 1.5;
    SE3 stepped = start;
    for (int k = 0; k < kSteps; ++k) stepped = IntegrateTwist(stepped, twist, duration / kSteps);
    const SE3 one_step = IntegrateTwist(start, twist, duration);
    const SE3 closed_form = start * ExpSE3(duration * twist.ToVector());
    // Exact exponential: many small steps equal one large one (up to rounding accumulation).
    ASSERT_LT(MaxAbs(stepped, one_step), kTol);
    ASSERT_LT(MaxAbs(one_step, closed_form), 1e-15);
  }
}

TEST_F(GeometryProperty, EulerStepsConvergeToTheExponential) {
  // An independent check of ExpSE3: first-order integration of dT/dt = T [xi]^ with
  // re-orthonormalisation converges to the same pose (error O(1/steps)).
  const Twist twist{Vec3(0.3, -0.1, 0.2), Vec3(0.4, 0.9, -0.6)};
  SE3 T = SE3::Identity();
  constexpr int kSteps = 200000;
  const double dt = 1.0 / kSteps;
  for (int k = 0; k < kSteps; ++k) {
    const Eigen::Matrix3d R = T.linear();
    T.translation() += R * twist.v * dt;
    Eigen::Matrix3d R_next = R + R * Hat(twist.w) * dt;
    T.linear() = Eigen::Quaterniond(R_next).normalized().toRotationMatrix();
  }
  EXPECT_LT(MaxAbs(T, ExpSE3(twist.ToVector())), 1e-5);
}

TEST_F(GeometryProperty, TwistBetweenInvertsIntegrateTwist) {
  for (int i = 0; i < kTrials; ++i) {
    const SE3 from = RandomSE3();
    const SE3 to = RandomSE3();
    const double dt = Uniform(0.01, 2.0);
    ASSERT_LT(MaxAbs(IntegrateTwist(from, TwistBetween(from, to, dt), dt), to), kTol);
  }
}

}  // namespace
}  // namespace rarbot
