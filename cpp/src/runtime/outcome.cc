#include "rarbot/runtime/outcome.h"

#include <array>
#include <stdexcept>
#include <string>
#include <utility>

namespace rarbot::runtime {
namespace {
constexpr std::array<std::pair<Outcome, std::string_view>, 14> kNames{{
    {Outcome::kSuccess, "success"},
    {Outcome::kAligned, "aligned"},
    {Outcome::kAlignMaxIterations, "align_max_iterations"},
    {Outcome::kAlignTimeLimit, "align_time_limit"},
    {Outcome::kNonFiniteOutput, "non_finite_output"},
    {Outcome::kWorkspaceViolation, "workspace_violation"},
    {Outcome::kSpeedLimit, "speed_limit"},
    {Outcome::kAccelerationLimit, "acceleration_limit"},
    {Outcome::kWatchdog, "watchdog"},
    {Outcome::kInterrupted, "interrupted"},
    {Outcome::kRobotFailure, "robot_failure"},
    {Outcome::kObservationInvalid, "observation_invalid"},
    {Outcome::kModelError, "model_error"},
    {Outcome::kEmptyTrajectory, "empty_trajectory"},
}};
}  // namespace

std::string_view OutcomeName(Outcome outcome) {
  for (const auto& [o, name] : kNames)
    if (o == outcome) return name;
  return "unknown";
}

Outcome OutcomeFromName(std::string_view name) {
  for (const auto& [o, n] : kNames)
    if (n == name) return o;
  std::string known;
  for (const auto& [o, n] : kNames) known += (known.empty() ? "" : ", ") + std::string(n);
  throw std::invalid_argument("unknown outcome '" + std::string(name) + "' (expected one of " +
                              known + ")");
}

}  // namespace rarbot::runtime
