// Deployment (Algorithm 2): Retrieve -> Align -> Replay on any rarbot::Robot, one episode per
// call, each producing an EpisodeRecord. The robot is stopped whenever an episode ends abnormally.
#pragma once

#include <filesystem>
#include <memory>
#include <string>

#include "rarbot/robot.h"
#include "rarbot/runtime/episode_record.h"
#include "rarbot/runtime/guarded_robot.h"
#include "rarbot/runtime/index_config.h"
#include "rarbot/runtime/interfaces.h"
#include "rarbot/runtime/memory.h"
#include "rarbot/runtime/safety.h"
#include "rarbot/runtime/servo_loop.h"

namespace rarbot::runtime {

struct RuntimeConfig {
  AlignConfig align;
  SafetyLimits safety;
  IndexConfig index;          // the retrieval index Load builds (exact, or FAISS when built)
  bool replay = true;         // false: stop after alignment (for alignment-only evaluation)
  bool handle_sigint = true;  // install the SIGINT / SIGTERM handler for an episode's duration
  int intra_op_threads = 0;   // LibTorch intra-op threads for the loaded models (0: default)
  // Run every robot call of an episode under a deadline (GuardedRobot): a driver call that
  // hangs stops the arm and ends the episode kWatchdog, naming the method.
  bool guard_calls = true;
  CallDeadlines deadlines;
};

// Throws std::invalid_argument naming the field.
void ValidateRuntimeConfig(const RuntimeConfig& config);

// Where the deployment artefacts live.
struct RuntimePaths {
  std::filesystem::path buffer;           // memory buffer directory
  std::filesystem::path alignment_model;  // models/<name>/ (manifest.json + model.ts)
  std::filesystem::path encoder_model;    // models/<name>/
};

// Checks the components agree: image sizes of encoder, aligner and buffer; the encoder name,
// weights hash and dimension of the buffer's features vs the encoder. Throws
// std::invalid_argument with every mismatch named (component, field, both values).
void CheckAgreement(const Encoder& encoder, const AlignmentPredictor& aligner,
                    const Memory& memory);

class Runtime {
 public:
  Runtime(std::shared_ptr<Encoder> encoder, std::shared_ptr<AlignmentPredictor> aligner,
          Memory memory, RuntimeConfig config);

  // Loads the TorchScript exports and the memory buffer (features for the encoder's name and
  // weights hash; error if absent). Available when the models and buffer components are built.
  static std::unique_ptr<Runtime> Load(const RuntimePaths& paths, RuntimeConfig config);

  // One episode on the robot. Never throws for robot, model or safety failures.
  EpisodeRecord RunEpisode(Robot& robot, int episode = 0);

  // Replaces the safety limits (e.g. the workspace box of the current scene); validated.
  void SetSafetyLimits(const SafetyLimits& limits);
  // Replaces the alignment settings (e.g. the refinement's camera model from the driver).
  void SetAlignConfig(const AlignConfig& align);

  const Memory& memory() const { return memory_; }
  const RuntimeConfig& config() const { return config_; }
  Encoder& encoder() { return *encoder_; }
  AlignmentPredictor& aligner() { return *aligner_; }

 private:
  std::shared_ptr<Encoder> encoder_;
  std::shared_ptr<AlignmentPredictor> aligner_;
  Memory memory_;
  RuntimeConfig config_;
  std::unique_ptr<ServoLoop> loop_;
};

}  // namespace rarbot::runtime
