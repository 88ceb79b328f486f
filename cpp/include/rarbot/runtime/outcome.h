// How an episode (or one of its phases) ended: a closed set of named reasons, each with a
// stable string used in episode records and result tables.
#pragma once

#include <string>
#include <string_view>

namespace rarbot::runtime {

enum class Outcome {
  kSuccess = 0,         // aligned and replayed (task success is judged separately, e.g. in sim)
  kAligned,             // alignment phase converged (intermediate)
  kAlignMaxIterations,  // alignment did not converge within max_iterations
  kAlignTimeLimit,      // alignment did not converge within time_limit_s
  kNonFiniteOutput,     // a network produced NaN or Inf
  kWorkspaceViolation,  // a commanded pose would leave the workspace box
  kSpeedLimit,          // a commanded twist exceeds the linear or angular speed limit
  kAccelerationLimit,   // a commanded twist changes faster than the acceleration limit
  kWatchdog,            // a control step overran the watchdog period
  kInterrupted,         // SIGINT (or RequestInterrupt) during the episode
  kRobotFailure,        // the robot refused or failed a motion command
  kObservationInvalid,  // the camera gave an image of the wrong size or with invalid values
  kModelError,          // a network or the index threw
  kEmptyTrajectory,     // the retrieved demonstration has no trajectory to replay
};

std::string_view OutcomeName(Outcome outcome);
// Parses a name produced by OutcomeName; throws std::invalid_argument otherwise.
Outcome OutcomeFromName(std::string_view name);

// An outcome and the human-readable detail (which limit, which value).
struct Status {
  Outcome outcome = Outcome::kSuccess;
  std::string detail;
  bool ok() const { return outcome == Outcome::kSuccess || outcome == Outcome::kAligned; }
  static Status Ok(Outcome o = Outcome::kSuccess) { return {o, {}}; }
  static Status Fail(Outcome o, std::string why) { return {o, std::move(why)}; }
};

}  // namespace rarbot::runtime
