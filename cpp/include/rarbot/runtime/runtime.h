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
#include "rarbot/runtime/policy.h"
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
  // The memory holds the first N demonstrations of each object, in the buffer's order (0: all):
  // the paper's protocol uses one per object unless told otherwise (its data-scaling
  // experiment, 10). Applied by Runtime::Load and by the baselines' loaders (load.cc).
  int demos_per_object = 1;
};

// Throws std::invalid_argument naming the field.
void ValidateRuntimeConfig(const RuntimeConfig& config);

// Where the deployment artefacts live.
struct RuntimePaths {
  std::filesystem::path buffer;           // memory buffer directory
  std::filesystem::path alignment_model;  // models/<name>/ (manifest.json + model.ts)
  // models/<name>/; empty: no retrieval, for a non-goal-conditioned aligner only (BC-GUAPO),
  // whose runtime then holds no memory.
  std::filesystem::path encoder_model;
};

// The goal of one episode. Empty: retrieved (Algorithm 2). A demo's name (Demo::name, e.g.
// "demo_00003"): the oracle goal, no retrieval; that demo's bottleneck is the aligner's goal
// and its trajectory is replayed (alignment evaluated against the right bottleneck).
struct EpisodeGoal {
  std::string demo;
};

// Checks the components agree: image sizes of encoder, aligner and buffer; the encoder name,
// weights hash and dimension of the buffer's features vs the encoder. Throws
// std::invalid_argument with every mismatch named (component, field, both values).
void CheckAgreement(const Encoder& encoder, const AlignmentPredictor& aligner,
                    const Memory& memory);

class Runtime {
 public:
  // encoder may be null only for a non-goal-conditioned aligner (no retrieval); the memory may
  // then be empty (no demos, no index).
  Runtime(std::shared_ptr<Encoder> encoder, std::shared_ptr<AlignmentPredictor> aligner,
          Memory memory, RuntimeConfig config);

  // Loads the TorchScript exports and the memory buffer (features for the encoder's name and
  // weights hash; error if absent). Available when the models and buffer components are built.
  // Without paths.encoder_model: a non-goal-conditioned aligner and no memory (an aligner that
  // needs a goal is refused, naming its manifest and field goal_conditioned).
  static std::unique_ptr<Runtime> Load(const RuntimePaths& paths, RuntimeConfig config);

  // One episode on the robot. Never throws for robot, model or safety failures. Throws
  // std::invalid_argument before anything moves for a goal that names no demo of the memory
  // (listing those there are), and for an episode with nothing to run after the alignment (a
  // non-goal-conditioned aligner, no oracle goal, no interaction policy, replay on).
  // record.extra["goal"]: "oracle", "retrieved", or "none" (a non-goal aligner without one).
  EpisodeRecord RunEpisode(Robot& robot, int episode = 0, const EpisodeGoal& goal = {});

  // The memory's index of goal.demo (-1 when empty); throws as RunEpisode does, for what it
  // refuses before anything moves.
  int CheckEpisode(const EpisodeGoal& goal) const;

  // BC-GUAPO's "last inch" (paper Sec. IV-A): after kAligned, `policy` runs closed loop from
  // the aligned pose (the PolicyRunner's steps and checks under this runtime's safety limits,
  // call guard and interrupt handling; config.max_steps ends it) instead of the replay;
  // record.method "bc-guapo", one policy_steps entry per step. nullptr: replay again.
  // Throws std::invalid_argument for an invalid config or a policy without a finite dt > 0.
  void SetInteractionPolicy(std::shared_ptr<Policy> policy, PolicyRunConfig config = {});
  Policy* interaction_policy() const { return policy_.get(); }

  // Replaces the safety limits (e.g. the workspace box of the current scene); validated.
  void SetSafetyLimits(const SafetyLimits& limits);
  // Replaces the alignment settings (e.g. the refinement's camera model from the driver).
  void SetAlignConfig(const AlignConfig& align);

  const Memory& memory() const { return memory_; }
  const RuntimeConfig& config() const { return config_; }
  bool has_encoder() const { return encoder_ != nullptr; }
  Encoder& encoder() { return *encoder_; }  // has_encoder() only
  AlignmentPredictor& aligner() { return *aligner_; }

 private:
  std::unique_ptr<ServoLoop> MakeLoop() const;

  std::shared_ptr<Encoder> encoder_;
  std::shared_ptr<AlignmentPredictor> aligner_;
  Memory memory_;
  RuntimeConfig config_;
  std::unique_ptr<ServoLoop> loop_;
  std::shared_ptr<Policy> policy_;  // the interaction phase's policy (BC-GUAPO), or replay
  PolicyRunConfig policy_config_;
};

}  // namespace rarbot::runtime
