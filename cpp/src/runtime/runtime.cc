#include "rarbot/runtime/runtime.h"

#include <chrono>
#include <cmath>
#include <optional>
#include <stdexcept>
#include <string>

#include "rarbot/runtime/replay.h"

namespace rarbot::runtime {
namespace {

void StopQuietly(Robot& robot) {
  try {
    robot.stop();
  } catch (
      ...) {  // stop() must never throw; a driver that does is not allowed to crash the runtime
  }
}

}  // namespace

void ValidateRuntimeConfig(const RuntimeConfig& c) {
  if (c.demos_per_object < 0)
    throw std::invalid_argument(
        "RuntimeConfig.demos_per_object = " + std::to_string(c.demos_per_object) +
        " (expected >= 0; 0 keeps every demonstration)");
  ValidateAlignConfig(c.align);
  ValidateLimits(c.safety);
  ValidateIndexConfig(c.index);
  ValidateCallDeadlines(c.deadlines);
}

void CheckAgreement(const Encoder& encoder, const AlignmentPredictor& aligner,
                    const Memory& memory) {
  std::string errors;
  auto size = [](int h, int w) { return std::to_string(h) + "x" + std::to_string(w); };
  if (encoder.ImageHeight() != memory.image_height || encoder.ImageWidth() != memory.image_width)
    errors += "\n  encoder image_size " + size(encoder.ImageHeight(), encoder.ImageWidth()) +
              " != buffer image size " + size(memory.image_height, memory.image_width);
  if (aligner.ImageHeight() != memory.image_height || aligner.ImageWidth() != memory.image_width)
    errors += "\n  alignment model image_size " +
              size(aligner.ImageHeight(), aligner.ImageWidth()) + " != buffer image size " +
              size(memory.image_height, memory.image_width);
  if (encoder.EncoderName() != memory.encoder_name)
    errors += "\n  encoder name '" + encoder.EncoderName() + "' != buffer features encoder '" +
              memory.encoder_name + "'";
  if (encoder.WeightsHash() != memory.weights_hash)
    errors += "\n  encoder weights_hash '" + encoder.WeightsHash() +
              "' != buffer features weights_hash '" + memory.weights_hash + "'";
  if (!memory.index || encoder.Dim() != memory.index->Dim())
    errors += "\n  encoder dim " + std::to_string(encoder.Dim()) + " != buffer features dim " +
              std::to_string(memory.index ? memory.index->Dim() : 0);
  if (!errors.empty())
    throw std::invalid_argument("runtime components disagree (buffer " + memory.source +
                                ", encoder " + encoder.EncoderName() + ", alignment " +
                                aligner.Name() + "):" + errors);
}

Runtime::Runtime(std::shared_ptr<Encoder> encoder, std::shared_ptr<AlignmentPredictor> aligner,
                 Memory memory, RuntimeConfig config)
    : encoder_(std::move(encoder)),
      aligner_(std::move(aligner)),
      memory_(std::move(memory)),
      config_(config) {
  if (!aligner_) throw std::invalid_argument("Runtime: the alignment model is required");
  if (!encoder_ && aligner_->GoalConditioned())
    throw std::invalid_argument("Runtime: alignment model " + aligner_->Name() +
                                " is goal-conditioned and needs the retrieval encoder (expected "
                                "an encoder, or an aligner with goal_conditioned false)");
  ValidateRuntimeConfig(config_);
  if (encoder_) {
    ValidateMemory(memory_);
    CheckAgreement(*encoder_, *aligner_, memory_);
  } else if (memory_.index) {
    throw std::invalid_argument("Runtime: memory " + memory_.source +
                                " has a feature index but no encoder to query it with");
  }
  loop_ = MakeLoop();
}

std::unique_ptr<ServoLoop> Runtime::MakeLoop() const {
  if (encoder_)
    return std::make_unique<ServoLoop>(*encoder_, *memory_.index, memory_.demos, *aligner_,
                                       config_.align, config_.safety);
  return std::make_unique<ServoLoop>(memory_.demos, *aligner_, config_.align, config_.safety);
}

void Runtime::SetSafetyLimits(const SafetyLimits& limits) {
  ValidateLimits(limits);
  config_.safety = limits;
  loop_ = MakeLoop();
}

void Runtime::SetAlignConfig(const AlignConfig& align) {
  ValidateAlignConfig(align);
  const RuntimeConfig previous = config_;
  config_.align = align;
  try {
    loop_ = MakeLoop();  // refuses what the aligner cannot do (refine without a goal)
  } catch (...) {
    config_ = previous;
    throw;
  }
}

void Runtime::SetInteractionPolicy(std::shared_ptr<Policy> policy, PolicyRunConfig config) {
  ValidatePolicyRunConfig(config);
  if (policy && (!(policy->Dt() > 0) || !std::isfinite(policy->Dt())))
    throw std::invalid_argument("Runtime::SetInteractionPolicy: policy " + policy->Name() +
                                " has dt " + std::to_string(policy->Dt()) +
                                " (expected a finite dt > 0 s)");
  policy_ = std::move(policy);
  policy_config_ = config;
}

int Runtime::CheckEpisode(const EpisodeGoal& goal) const {
  if (goal.demo.empty()) {
    if (!aligner_->GoalConditioned() && !policy_ && config_.replay)
      throw std::invalid_argument(
          "Runtime: alignment model " + aligner_->Name() +
          " is not goal-conditioned, so no demonstration is retrieved whose trajectory could be "
          "replayed (expected an interaction policy, SetInteractionPolicy / --method bc-guapo; "
          "an oracle goal; or replay = false)");
    return -1;
  }
  for (std::size_t i = 0; i < memory_.demos.size(); ++i)
    if (memory_.demos[i].name == goal.demo) return static_cast<int>(i);
  std::string names;
  for (std::size_t i = 0; i < memory_.demos.size() && i < 20; ++i)
    names += (i ? ", " : "") + memory_.demos[i].name + " (" + memory_.demos[i].object_id + ")";
  if (memory_.demos.size() > 20)
    names += ", and " + std::to_string(memory_.demos.size() - 20) + " more";
  throw std::invalid_argument(
      "oracle goal: demo '" + goal.demo + "' is not in the memory of " + memory_.source +
      " (expected one of: " + (names.empty() ? std::string("none, the memory is empty") : names) +
      ")");
}

EpisodeRecord Runtime::RunEpisode(Robot& driver, int episode, const EpisodeGoal& goal) {
  using Clock = std::chrono::steady_clock;
  const int goal_demo = CheckEpisode(goal);  // before anything moves
  const bool goal_conditioned = aligner_->GoalConditioned();
  // Every driver call of the episode under a deadline, on one worker thread.
  std::optional<GuardedRobot> guard;
  if (config_.guard_calls) guard.emplace(driver, config_.deadlines);
  Robot& robot = guard ? static_cast<Robot&>(*guard) : driver;
  // Installed for this episode only if nobody (e.g. rarbot-deploy, for its whole run) did already.
  const bool installed =
      config_.handle_sigint && !SigintHandlerInstalled() && InstallSigintHandler();
  EpisodeRecord record;
  record.episode = episode;
  if (policy_) record.method = "bc-guapo";
  record.extra["goal"] = goal_demo >= 0 ? "oracle" : goal_conditioned ? "retrieved" : "none";
  auto finish = [&](Status s) {
    // A call that hung ends the episode as a watchdog stop, whatever the phase made of it.
    if (guard && guard->lost() && s.outcome != Outcome::kWatchdog)
      s = Status::Fail(Outcome::kWatchdog, guard->lost_reason() + " (" + s.detail + ")");
    record.outcome = s.outcome;
    record.detail = std::move(s.detail);
    if (record.outcome != Outcome::kSuccess) StopQuietly(robot);
    if (installed) RestoreSigintHandler();
    return record;
  };
  auto set_demo = [&] {
    if (record.demo >= 0) {
      const Demo& d = memory_.demos[static_cast<std::size_t>(record.demo)];
      record.demo_name = d.name;
      record.demo_object = d.object_id;
    }
  };
  // The robot's clock around each phase, for the record (a failing clock already fails the
  // phase itself, with its reason).
  auto robot_time = [&robot] {
    double t = 0.0;
    return ReadRobotClock(robot, t).ok() ? t : std::nan("");
  };
  try {
    const auto t0 = Clock::now();
    const double r0 = robot_time();
    Status s = loop_->Run(robot, record, goal_demo);
    record.align_s = std::chrono::duration<double>(Clock::now() - t0).count();
    const double r1 = robot_time();
    record.align_robot_s = std::isfinite(r1 - r0) ? r1 - r0 : 0.0;
    set_demo();
    if (s.outcome != Outcome::kAligned) return finish(std::move(s));
    record.aligned = true;
    if (!config_.replay) return finish(Status::Ok());
    if (policy_)  // the last inch by the policy, from the aligned pose (sets replay_s itself)
      return finish(
          RunPolicySteps(*policy_, policy_config_.max_steps, config_.safety, robot, record));
    const auto t1 = Clock::now();
    s = Replay(robot, memory_.demos[static_cast<std::size_t>(record.demo)].trajectory,
               config_.safety, record);
    record.replay_s = std::chrono::duration<double>(Clock::now() - t1).count();
    const double r2 = robot_time();
    record.replay_robot_s = std::isfinite(r2 - r1) ? r2 - r1 : 0.0;
    return finish(std::move(s));
  } catch (const std::exception& e) {
    set_demo();
    return finish(Status::Fail(Outcome::kModelError, std::string("unexpected error: ") + e.what()));
  }
}

}  // namespace rarbot::runtime
