#include "rarbot/runtime/safety.h"

#include <algorithm>
#include <atomic>
#include <cmath>
#include <csignal>
#include <cstdio>
#include <stdexcept>
#include <string>

namespace rarbot::runtime {
namespace {

std::string Fmt(const char* fmt, double a, double b = 0, double c = 0, double d = 0) {
  char buf[256];
  std::snprintf(buf, sizeof buf, fmt, a, b, c, d);
  return buf;
}

std::atomic<bool> g_interrupt{false};
static_assert(std::atomic<bool>::is_always_lock_free, "the SIGINT flag must be lock-free");
// The handlers that were active before InstallSigintHandler, for SIGINT and SIGTERM.
struct sigaction g_previous_int {};
struct sigaction g_previous_term {};
std::atomic<bool> g_installed{false};

// SIGINT (Ctrl-C) and SIGTERM (kill, a supervisor stopping the process) alike.
extern "C" void OnSigint(int) { g_interrupt.store(true, std::memory_order_relaxed); }

}  // namespace

void ValidateLimits(const SafetyLimits& l) {
  auto positive = [](double v, const char* field) {
    if (!(v > 0.0))
      throw std::invalid_argument(std::string("SafetyLimits.") + field + " = " + std::to_string(v) +
                                  " (expected > 0)");
  };
  positive(l.max_linear_speed, "max_linear_speed");
  positive(l.max_angular_speed, "max_angular_speed");
  positive(l.max_linear_accel, "max_linear_accel");
  positive(l.max_angular_accel, "max_angular_accel");
  if (!(l.watchdog_s >= 0.0))
    throw std::invalid_argument("SafetyLimits.watchdog_s = " + std::to_string(l.watchdog_s) +
                                " (expected >= 0; 0 disables)");
  for (int i = 0; i < 3; ++i) {
    if (std::isnan(l.workspace_min[i]) || std::isnan(l.workspace_max[i]) ||
        !(l.workspace_min[i] < l.workspace_max[i])) {
      throw std::invalid_argument("SafetyLimits.workspace: axis " + std::to_string(i) + " min " +
                                  std::to_string(l.workspace_min[i]) + " max " +
                                  std::to_string(l.workspace_max[i]) + " (expected min < max)");
    }
  }
}

bool AllFinite(const Pose4& p) {
  return std::isfinite(p.x) && std::isfinite(p.y) && std::isfinite(p.z) && std::isfinite(p.theta);
}
bool AllFinite(const Twist& t) { return t.v.allFinite() && t.w.allFinite(); }

Status CheckFinite(const Pose4& p, const char* what) {
  if (AllFinite(p)) return Status::Ok();
  return Status::Fail(
      Outcome::kNonFiniteOutput,
      std::string(what) + " is not finite: " + Fmt("(%g, %g, %g, %g)", p.x, p.y, p.z, p.theta));
}

Status CheckFinite(const Twist& t, const char* what) {
  if (AllFinite(t)) return Status::Ok();
  return Status::Fail(Outcome::kNonFiniteOutput,
                      std::string(what) + " is not finite: v " +
                          Fmt("(%g, %g, %g)", t.v.x(), t.v.y(), t.v.z()) + " w " +
                          Fmt("(%g, %g, %g)", t.w.x(), t.w.y(), t.w.z()));
}

Status CheckWorkspace(const SafetyLimits& l, const Vec3& p, const char* what) {
  if ((p.array() >= l.workspace_min.array()).all() && (p.array() <= l.workspace_max.array()).all())
    return Status::Ok();
  return Status::Fail(Outcome::kWorkspaceViolation,
                      std::string(what) + " " + Fmt("(%.4f, %.4f, %.4f)", p.x(), p.y(), p.z()) +
                          " is outside the workspace box " +
                          Fmt("[%.3f, %.3f] x ", l.workspace_min.x(), l.workspace_max.x()) +
                          Fmt("[%.3f, %.3f] x ", l.workspace_min.y(), l.workspace_max.y()) +
                          Fmt("[%.3f, %.3f]", l.workspace_min.z(), l.workspace_max.z()));
}

Status CheckTwist(const SafetyLimits& l, const Twist& twist, const Twist& previous, double dt) {
  const double v = twist.v.norm(), w = twist.w.norm();
  if (v > l.max_linear_speed)
    return Status::Fail(
        Outcome::kSpeedLimit,
        Fmt("linear speed %.4f m/s exceeds max_linear_speed %.4f m/s", v, l.max_linear_speed));
  if (w > l.max_angular_speed)
    return Status::Fail(Outcome::kSpeedLimit,
                        Fmt("angular speed %.4f rad/s exceeds max_angular_speed %.4f rad/s", w,
                            l.max_angular_speed));
  if (dt > 0) {
    const double a = (twist.v - previous.v).norm() / dt, alpha = (twist.w - previous.w).norm() / dt;
    if (a > l.max_linear_accel)
      return Status::Fail(Outcome::kAccelerationLimit,
                          Fmt("linear acceleration %.3f m/s^2 exceeds max_linear_accel %.3f m/s^2",
                              a, l.max_linear_accel));
    if (alpha > l.max_angular_accel)
      return Status::Fail(
          Outcome::kAccelerationLimit,
          Fmt("angular acceleration %.3f rad/s^2 exceeds max_angular_accel %.3f rad/s^2", alpha,
              l.max_angular_accel));
  }
  return Status::Ok();
}

Status CheckWatchdog(const SafetyLimits& l, double elapsed_s, const char* what) {
  if (l.watchdog_s <= 0.0 || elapsed_s <= l.watchdog_s) return Status::Ok();
  return Status::Fail(Outcome::kWatchdog,
                      std::string(what) + Fmt(" took %.3f s, over the watchdog period %.3f s",
                                              elapsed_s, l.watchdog_s));
}

Status ReadRobotClock(Robot& robot, double& t) {
  try {
    t = robot.now();
  } catch (const RobotCallTimeout& e) {
    return Status::Fail(Outcome::kWatchdog, std::string("robot now() timed out: ") + e.what());
  } catch (const std::exception& e) {
    return Status::Fail(Outcome::kRobotFailure, std::string("robot now() threw: ") + e.what());
  }
  if (!std::isfinite(t)) return Status::Fail(Outcome::kRobotFailure, "robot now() is not finite");
  return Status::Ok();
}

Pose4 ClipStep(const Pose4& d, double max_step_m, double max_step_rad) {
  Pose4 out = d;
  const double n = std::sqrt(d.x * d.x + d.y * d.y + d.z * d.z);
  if (n > max_step_m && n > 0) {
    const double s = max_step_m / n;
    out.x *= s;
    out.y *= s;
    out.z *= s;
  }
  out.theta = std::clamp(d.theta, -max_step_rad, max_step_rad);
  return out;
}

bool InstallSigintHandler() {
  if (g_installed.exchange(true)) return true;
  struct sigaction sa {};
  sa.sa_handler = OnSigint;
  sigemptyset(&sa.sa_mask);
  sa.sa_flags = 0;
  if (sigaction(SIGINT, &sa, &g_previous_int) != 0) {
    g_installed.store(false);
    return false;
  }
  if (sigaction(SIGTERM, &sa, &g_previous_term) != 0) {
    sigaction(SIGINT, &g_previous_int, nullptr);
    g_installed.store(false);
    return false;
  }
  return true;
}

bool SigintHandlerInstalled() { return g_installed.load(); }

void RestoreSigintHandler() {
  if (!g_installed.exchange(false)) return;
  sigaction(SIGINT, &g_previous_int, nullptr);
  sigaction(SIGTERM, &g_previous_term, nullptr);
}

bool InterruptRequested() { return g_interrupt.load(std::memory_order_relaxed); }
void RequestInterrupt() { g_interrupt.store(true, std::memory_order_relaxed); }
void ClearInterrupt() { g_interrupt.store(false, std::memory_order_relaxed); }

}  // namespace rarbot::runtime
