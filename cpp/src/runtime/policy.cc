// PolicyRunner: a closed-loop policy on a robot, under the runtime's safety limits, call guard
// and interrupt handling (the same checks Replay applies to a demonstration's twists).
#include "rarbot/runtime/policy.h"

#include <chrono>
#include <cmath>
#include <optional>
#include <stdexcept>
#include <string>

#include "rarbot/runtime/image_fit.h"

namespace rarbot::runtime {
namespace {

using Clock = std::chrono::steady_clock;
double Ms(Clock::time_point a, Clock::time_point b) {
  return std::chrono::duration<double, std::milli>(b - a).count();
}

void StopQuietly(Robot& robot) {
  try {
    robot.stop();
  } catch (...) {  // stop() must never throw; a driver that does must not crash the runtime
  }
}

}  // namespace

void ValidatePolicyRunConfig(const PolicyRunConfig& c) {
  if (c.max_steps < 1)
    throw std::invalid_argument("PolicyRunConfig.max_steps = " + std::to_string(c.max_steps) +
                                " (expected >= 1)");
  ValidateCallDeadlines(c.deadlines);
}

PolicyRunner::PolicyRunner(std::shared_ptr<Policy> policy, PolicyRunConfig config,
                           SafetyLimits limits)
    : policy_(std::move(policy)), config_(config), limits_(limits) {
  if (!policy_) throw std::invalid_argument("PolicyRunner: policy is null");
  ValidatePolicyRunConfig(config_);
  ValidateLimits(limits_);
  if (!(policy_->Dt() > 0) || !std::isfinite(policy_->Dt()))
    throw std::invalid_argument("PolicyRunner: policy " + policy_->Name() + " has dt " +
                                std::to_string(policy_->Dt()) + " (expected a finite dt > 0 s)");
}

void PolicyRunner::SetSafetyLimits(const SafetyLimits& limits) {
  ValidateLimits(limits);
  limits_ = limits;
}

Status RunPolicySteps(Policy& policy, int max_steps, const SafetyLimits& limits, Robot& robot,
                      EpisodeRecord& record) {
  const double dt = policy.Dt();
  const int height = policy.ImageHeight(), width = policy.ImageWidth();
  const auto t_start = Clock::now();
  double robot_t0 = std::nan("");
  auto done = [&](Status s) {
    record.replay_s = std::chrono::duration<double>(Clock::now() - t_start).count();
    double t = 0.0;
    if (std::isfinite(robot_t0) && ReadRobotClock(robot, t).ok())
      record.replay_robot_s = t - robot_t0;
    return s;
  };
  auto at = [&done](int step, Status s) {
    s.detail += " (policy step " + std::to_string(step) + ")";
    return done(std::move(s));
  };
  try {
    policy.Reset();
    if (Status s = ReadRobotClock(robot, robot_t0); !s.ok()) return done(std::move(s));
    Twist previous;  // the arm is at rest when the loop starts
    double gripper = std::nan("");
    for (int step = 0; step < max_steps; ++step) {
      if (InterruptRequested()) return at(step, Status::Fail(Outcome::kInterrupted, "interrupted"));
      PolicyStepRecord sr;
      sr.step = step;
      const auto t0 = Clock::now();
      RgbdImage live;
      try {
        const RgbdImage raw = robot.observe();
        CheckObservation(raw, "robot observe()");
        live = FitObservation(raw, std::nullopt, height, width).image;
      } catch (const RobotCallTimeout& e) {
        return at(step, Status::Fail(Outcome::kWatchdog,
                                     std::string("observe() timed out: ") + e.what()));
      } catch (const std::invalid_argument& e) {
        return at(step, Status::Fail(Outcome::kObservationInvalid,
                                     std::string("invalid observation: ") + e.what()));
      }
      const auto t1 = Clock::now();
      PolicyAction a;
      try {
        a = policy.Act(live);
      } catch (const std::exception& e) {  // a network or the index threw
        return at(step, Status::Fail(Outcome::kModelError, policy.Name() + " threw: " + e.what()));
      }
      const auto t2 = Clock::now();
      sr.twist = a.twist;
      sr.gripper = a.gripper;
      sr.demo = a.demo;
      sr.demo_step = a.step;
      sr.similarity = a.similarity;
      sr.observe_ms = Ms(t0, t1);
      sr.act_ms = Ms(t1, t2);
      record.policy_steps.push_back(sr);
      PolicyStepRecord& kept = record.policy_steps.back();
      if (Status s = CheckFinite(a.twist, "policy twist"); !s.ok()) return at(step, s);
      if (!std::isfinite(a.gripper) || a.gripper < 0.0 || a.gripper > 1.0)
        return at(step, Status::Fail(Outcome::kNonFiniteOutput,
                                     "policy gripper command " + std::to_string(a.gripper) +
                                         " (expected a finite value in [0, 1])"));
      if (Status s = CheckTwist(limits, a.twist, previous, dt); !s.ok()) return at(step, s);
      const Pose4 here = robot.ee_pose();
      if (!AllFinite(here))
        return at(step, Status::Fail(Outcome::kRobotFailure, "robot ee_pose is not finite"));
      const Vec3 next = IntegrateTwist(EndEffectorToSE3(here), a.twist, dt).translation();
      if (Status s = CheckWorkspace(limits, next, "policy target"); !s.ok()) return at(step, s);
      double c0 = 0.0, c1 = 0.0;
      if (Status s = ReadRobotClock(robot, c0); !s.ok()) return at(step, s);
      if (a.gripper != gripper) {
        gripper = a.gripper;
        robot.set_gripper(gripper);
      }
      const MoveResult r = robot.apply_twist(a.twist, dt);
      if (r.timed_out)
        return at(step, Status::Fail(Outcome::kWatchdog, "apply_twist timed out: " + r.reason));
      if (!r.ok)
        return at(step, Status::Fail(Outcome::kRobotFailure, "apply_twist failed: " + r.reason));
      ++record.replay_steps;
      kept.executed = r.executed_twist;
      if (r.executed_twist) {
        const double clip =
            (r.executed_twist->ToVector() - a.twist.ToVector()).cwiseAbs().maxCoeff();
        if (clip > 1e-9) ++record.replay_clipped_steps;
        record.replay_max_clip = std::max(record.replay_max_clip, clip);
      }
      kept.command_ms = Ms(t2, Clock::now());
      if (Status s = ReadRobotClock(robot, c1); !s.ok()) return at(step, s);
      if (Status s = CheckWatchdog(limits, c1 - c0, "policy step"); !s.ok()) return at(step, s);
      previous = a.twist;
    }
    return done(Status::Ok());
  } catch (const RobotCallTimeout& e) {  // ee_pose or set_gripper past its deadline
    return done(Status::Fail(Outcome::kWatchdog,
                             std::string("robot call timed out during the policy: ") + e.what()));
  } catch (const std::exception& e) {
    return done(Status::Fail(Outcome::kRobotFailure,
                             std::string("robot threw during the policy: ") + e.what()));
  }
}

EpisodeRecord PolicyRunner::RunEpisode(Robot& driver, int episode) {
  std::optional<GuardedRobot> guard;
  if (config_.guard_calls) guard.emplace(driver, config_.deadlines);
  Robot& robot = guard ? static_cast<Robot&>(*guard) : driver;
  const bool installed =
      config_.handle_sigint && !SigintHandlerInstalled() && InstallSigintHandler();
  EpisodeRecord record;
  record.episode = episode;
  record.method = policy_->Method();
  Status s = RunPolicySteps(*policy_, config_.max_steps, limits_, robot, record);
  if (guard && guard->lost() && s.outcome != Outcome::kWatchdog)
    s = Status::Fail(Outcome::kWatchdog, guard->lost_reason() + " (" + s.detail + ")");
  if (!record.policy_steps.empty()) {  // the last frame looked at, for the summary line
    const PolicyStepRecord& last = record.policy_steps.back();
    record.demo = last.demo;
    record.similarity = last.similarity;
    if (const Demo* d = policy_->DemoAt(last.demo)) {
      record.demo_name = d->name;
      record.demo_object = d->object_id;
    }
  }
  record.outcome = s.outcome;
  record.detail = std::move(s.detail);
  if (record.outcome != Outcome::kSuccess) StopQuietly(robot);
  if (installed) RestoreSigintHandler();
  return record;
}

}  // namespace rarbot::runtime
