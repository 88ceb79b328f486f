// Safety: limits on every command the runtime sends, guards on every network output, a watchdog
// on the control period and a signal-safe interrupt flag. A violation ends the episode with a
// named Outcome (never an exception, never a crash) and the caller stops the robot.
#pragma once

#include <limits>
#include <string>

#include "rarbot/geometry.h"
#include "rarbot/robot.h"
#include "rarbot/runtime/outcome.h"

namespace rarbot::runtime {

struct SafetyLimits {
  // Axis-aligned workspace box for the end-effector position (world frame, metres).
  Vec3 workspace_min = Vec3::Constant(-std::numeric_limits<double>::infinity());
  Vec3 workspace_max = Vec3::Constant(std::numeric_limits<double>::infinity());
  double max_linear_speed = 0.5;    // m/s, |v| of a commanded twist
  double max_angular_speed = 3.0;   // rad/s, |w| of a commanded twist
  double max_linear_accel = 10.0;   // m/s^2, |v_t - v_{t-1}| / dt
  double max_angular_accel = 60.0;  // rad/s^2
  // Maximum duration of one control step (one align iteration, one replayed twist) on the
  // robot's clock (Robot::now(): wall time on a real arm, simulated time in sim), seconds;
  // 0 disables the watchdog.
  double watchdog_s = 5.0;
};

// Throws std::invalid_argument naming the field when a limit is not positive / the box is empty.
void ValidateLimits(const SafetyLimits& limits);

bool AllFinite(const Pose4& p);
bool AllFinite(const Twist& t);

// kNonFiniteOutput when any component is NaN/Inf; `what` names the source in the detail.
Status CheckFinite(const Pose4& p, const char* what);
Status CheckFinite(const Twist& t, const char* what);
// kWorkspaceViolation when position is outside the box.
Status CheckWorkspace(const SafetyLimits& limits, const Vec3& position, const char* what);
// kSpeedLimit / kAccelerationLimit for a twist commanded after `previous`, held for dt.
Status CheckTwist(const SafetyLimits& limits, const Twist& twist, const Twist& previous, double dt);
// kWatchdog when elapsed_s exceeds the watchdog period.
Status CheckWatchdog(const SafetyLimits& limits, double elapsed_s, const char* what);
// t = robot.now() (the clock the watchdog and time limits measure); kRobotFailure when the
// driver's clock throws or is not finite, kWatchdog when it is past its deadline
// (RobotCallTimeout from the call guard).
Status ReadRobotClock(Robot& robot, double& t);

// Per-step clipping of a move_by displacement: the translation is scaled down to at most
// max_step_m (direction kept), the rotation clamped to +-max_step_rad.
Pose4 ClipStep(const Pose4& d, double max_step_m, double max_step_rad);

// ---- interrupt: SIGINT / SIGTERM set a lock-free atomic flag, the loops poll it every step
// and the call guard (guarded_robot.h) while a driver call blocks ----
// Installs the handler for SIGINT and SIGTERM (idempotent; the name predates SIGTERM); returns
// false if sigaction failed (then neither is installed).
bool InstallSigintHandler();
// Whether the handler is installed (by anyone: an outer caller keeps it across episodes).
bool SigintHandlerInstalled();
// Restores the SIGINT and SIGTERM handlers that were active before InstallSigintHandler.
void RestoreSigintHandler();
bool InterruptRequested();
void RequestInterrupt();  // async-signal-safe
void ClearInterrupt();

}  // namespace rarbot::runtime
