#include "rarbot/runtime/safety.h"

#include <gtest/gtest.h>

#include <cmath>
#include <csignal>

namespace rarbot::runtime {
namespace {

TEST(Safety, FiniteGuard) {
  EXPECT_TRUE(CheckFinite(Pose4{1, 2, 3, 4}, "x").ok());
  const Status s = CheckFinite(Pose4{1, std::nan(""), 3, 4}, "alignment output");
  EXPECT_EQ(s.outcome, Outcome::kNonFiniteOutput);
  EXPECT_NE(s.detail.find("alignment output"), std::string::npos);
  Twist t;
  t.w.z() = INFINITY;
  EXPECT_EQ(CheckFinite(t, "twist").outcome, Outcome::kNonFiniteOutput);
}

TEST(Safety, WorkspaceBox) {
  SafetyLimits l;
  l.workspace_min = Vec3(0, -0.5, 0.05);
  l.workspace_max = Vec3(0.8, 0.5, 0.6);
  EXPECT_TRUE(CheckWorkspace(l, Vec3(0.4, 0, 0.3), "p").ok());
  const Status s = CheckWorkspace(l, Vec3(0.4, 0, 0.01), "alignment target");
  EXPECT_EQ(s.outcome, Outcome::kWorkspaceViolation);
  EXPECT_NE(s.detail.find("0.0100"), std::string::npos) << s.detail;
}

TEST(Safety, SpeedAndAcceleration) {
  SafetyLimits l;
  l.max_linear_speed = 0.1;
  l.max_angular_speed = 1.0;
  l.max_linear_accel = 1.0;
  l.max_angular_accel = 10.0;
  Twist rest, slow, fast, spin;
  slow.v = Vec3(0.04, 0, 0);
  fast.v = Vec3(0.2, 0, 0);
  spin.w = Vec3(0, 0, 2.0);
  EXPECT_TRUE(CheckTwist(l, slow, rest, 0.05).ok());  // 0.8 m/s^2
  EXPECT_EQ(CheckTwist(l, fast, rest, 0.05).outcome, Outcome::kSpeedLimit);
  EXPECT_EQ(CheckTwist(l, spin, rest, 0.05).outcome, Outcome::kSpeedLimit);
  Twist jump;
  jump.v = Vec3(0.09, 0, 0);
  EXPECT_EQ(CheckTwist(l, jump, rest, 0.05).outcome, Outcome::kAccelerationLimit);  // 1.8 m/s^2
  EXPECT_TRUE(CheckTwist(l, jump, slow, 0.05).ok());
}

TEST(Safety, Watchdog) {
  SafetyLimits l;
  l.watchdog_s = 0.1;
  EXPECT_TRUE(CheckWatchdog(l, 0.05, "step").ok());
  EXPECT_EQ(CheckWatchdog(l, 0.2, "step").outcome, Outcome::kWatchdog);
  l.watchdog_s = 0;  // disabled
  EXPECT_TRUE(CheckWatchdog(l, 100, "step").ok());
}

TEST(Safety, ClipStepKeepsDirection) {
  const Pose4 c = ClipStep({0.3, 0.4, 0, 1.0}, 0.05, 0.2);
  EXPECT_NEAR(std::hypot(c.x, c.y), 0.05, 1e-12);
  EXPECT_NEAR(c.x / c.y, 0.75, 1e-12);
  EXPECT_DOUBLE_EQ(c.theta, 0.2);
  const Pose4 small{0.001, 0, 0, -0.01};
  EXPECT_EQ(ClipStep(small, 0.05, 0.2), small);
}

TEST(Safety, ValidateLimitsNamesTheField) {
  SafetyLimits l;
  l.max_linear_speed = 0;
  try {
    ValidateLimits(l);
    FAIL();
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("max_linear_speed"), std::string::npos);
  }
  SafetyLimits box;
  box.workspace_min = Vec3(1, 0, 0);
  box.workspace_max = Vec3(0, 1, 1);
  EXPECT_THROW(ValidateLimits(box), std::invalid_argument);
}

TEST(Safety, SigintSetsTheFlag) {
  ClearInterrupt();
  ASSERT_TRUE(InstallSigintHandler());
  EXPECT_FALSE(InterruptRequested());
  std::raise(SIGINT);  // handled: the process keeps running
  EXPECT_TRUE(InterruptRequested());
  RestoreSigintHandler();
  ClearInterrupt();
  EXPECT_FALSE(InterruptRequested());
}

TEST(Safety, OuterHandlerIsKeptAcrossInstalls) {
  ASSERT_TRUE(InstallSigintHandler());
  EXPECT_TRUE(SigintHandlerInstalled());
  EXPECT_TRUE(InstallSigintHandler());  // idempotent
  RestoreSigintHandler();
  EXPECT_FALSE(SigintHandlerInstalled());
}

}  // namespace
}  // namespace rarbot::runtime
