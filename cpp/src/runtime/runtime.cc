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
  if (!encoder_ || !aligner_)
    throw std::invalid_argument("Runtime: encoder and alignment model are required");
  ValidateRuntimeConfig(config_);
  ValidateMemory(memory_);
  CheckAgreement(*encoder_, *aligner_, memory_);
  loop_ = std::make_unique<ServoLoop>(*encoder_, *memory_.index, memory_.demos, *aligner_,
                                      config_.align, config_.safety);
}

void Runtime::SetSafetyLimits(const SafetyLimits& limits) {
  ValidateLimits(limits);
  config_.safety = limits;
  loop_ = std::make_unique<ServoLoop>(*encoder_, *memory_.index, memory_.demos, *aligner_,
                                      config_.align, config_.safety);
}

void Runtime::SetAlignConfig(const AlignConfig& align) {
  ValidateAlignConfig(align);
  config_.align = align;
  loop_ = std::make_unique<ServoLoop>(*encoder_, *memory_.index, memory_.demos, *aligner_,
                                      config_.align, config_.safety);
}

EpisodeRecord Runtime::RunEpisode(Robot& driver, int episode) {
  using Clock = std::chrono::steady_clock;
  // Every driver call of the episode under a deadline, on one worker thread.
  std::optional<GuardedRobot> guard;
  if (config_.guard_calls) guard.emplace(driver, config_.deadlines);
  Robot& robot = guard ? static_cast<Robot&>(*guard) : driver;
  // Installed for this episode only if nobody (e.g. rarbot-deploy, for its whole run) did already.
  const bool installed =
      config_.handle_sigint && !SigintHandlerInstalled() && InstallSigintHandler();
  EpisodeRecord record;
  record.episode = episode;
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
    Status s = loop_->Run(robot, record);
    record.align_s = std::chrono::duration<double>(Clock::now() - t0).count();
    const double r1 = robot_time();
    record.align_robot_s = std::isfinite(r1 - r0) ? r1 - r0 : 0.0;
    set_demo();
    if (s.outcome != Outcome::kAligned) return finish(std::move(s));
    record.aligned = true;
    if (!config_.replay) return finish(Status::Ok());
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
