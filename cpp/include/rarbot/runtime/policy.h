// Closed-loop policies, the paper's baselines (Sec. IV-A): at every control step the wrist
// observation goes in and an end-effector twist and a gripper command come out, with no
// retrieval-then-alignment-then-replay decomposition. A TorchScript policy exported by Python
// (BC: forward(rgb u8[B,H,W,3], depth f32[B,H,W]) -> (twist f32[B,6], gripper f32[B,1])) and
// VINN (nearest frames of the demonstrations, below) implement the same interface, and
// PolicyRunner runs either on any rarbot::Robot through the same safety limits, call guard,
// interrupt handling and episode records as the method's Runtime.
#pragma once

#include <cstdint>
#include <filesystem>
#include <memory>
#include <string>
#include <vector>

#include "rarbot/geometry.h"
#include "rarbot/image.h"
#include "rarbot/robot.h"
#include "rarbot/runtime/episode_record.h"
#include "rarbot/runtime/feature_index.h"
#include "rarbot/runtime/guarded_robot.h"
#include "rarbot/runtime/index_config.h"
#include "rarbot/runtime/interfaces.h"
#include "rarbot/runtime/memory.h"
#include "rarbot/runtime/safety.h"

namespace rarbot::runtime {

// What a policy commands for one control step (held for the step's dt), plus what it looked at.
struct PolicyAction {
  Twist twist;         // end-effector frame, m/s and rad/s
  double gripper = 0;  // command in [0, 1]
  // Retrieval-based policies: the nearest demonstration frame (for the records), else -1 / 0.
  int demo = -1;
  int step = -1;
  float similarity = 0.0f;
};

class Policy {
 public:
  virtual ~Policy() = default;
  // The start of an episode (a policy with state forgets the previous one).
  virtual void Reset() {}
  // The action for the live observation (already of ImageHeight() x ImageWidth()).
  virtual PolicyAction Act(const RgbdImage& observation) = 0;
  virtual int ImageHeight() const = 0;
  virtual int ImageWidth() const = 0;
  // Seconds per control step: the rate of the demonstrations it learnt from.
  virtual double Dt() const = 0;
  virtual std::string Name() const = 0;    // e.g. "vinn(k=5, dino@0123456789ab)"
  virtual std::string Method() const = 0;  // "vinn", "bc", ... (episode records, results)
  // The demonstration an action's `demo` index names (records: demo_name, demo_object), or
  // nullptr for a policy without a memory.
  virtual const Demo* DemoAt(int /*demo*/) const { return nullptr; }
};

struct PolicyRunConfig {
  // The episode ends after this many steps (a policy has no notion of being done): 400 steps
  // at 20 Hz is 20 s, about twice the longest demonstration of the catalog (pour, ~9 s).
  int max_steps = 400;
  bool handle_sigint = true;  // install the SIGINT / SIGTERM handler for an episode's duration
  bool guard_calls = true;    // every robot call under a deadline (GuardedRobot)
  CallDeadlines deadlines;
};

// Throws std::invalid_argument naming the field.
void ValidatePolicyRunConfig(const PolicyRunConfig& config);

// The closed loop itself, the one both PolicyRunner and the Runtime's interaction phase
// (BC-GUAPO's last inch after the alignment) run: policy.Reset(), then up to max_steps steps on
// `robot` (guarded and interruptible as the caller set it up) with the checks PolicyRunner
// describes, the arm at rest at the first step. Appends one PolicyStepRecord per step; sets
// replay_steps, replay_clipped_steps, replay_max_clip, and replay_s / replay_robot_s (the
// loop's wall and robot time). Returns Ok after max_steps, the failure otherwise, naming the
// step (the robot is NOT stopped: the caller decides). Never throws for robot or model errors.
Status RunPolicySteps(Policy& policy, int max_steps, const SafetyLimits& limits, Robot& robot,
                      EpisodeRecord& record);

// Runs a policy closed loop: observe (CheckObservation, fitted to the policy's image size),
// act, check the twist (finite, speed and acceleration limits against the previous command,
// the workspace box for where it leads) and the gripper command (finite, in [0, 1]), send
// set_gripper when it changes and apply_twist for dt, watchdog on the robot's clock. The
// record: method, one PolicyStepRecord per step, replay_steps = twists sent, replay_s /
// replay_robot_s the loop's wall and robot time, outcome kSuccess when max_steps were sent
// (the task is judged by the caller, e.g. RunJudgedEpisode with the simulator's predicate).
class PolicyRunner {
 public:
  PolicyRunner(std::shared_ptr<Policy> policy, PolicyRunConfig config, SafetyLimits limits);

  // One episode. Never throws for robot, model or safety failures; the robot is stopped when
  // the episode ends abnormally.
  EpisodeRecord RunEpisode(Robot& robot, int episode = 0);

  void SetSafetyLimits(const SafetyLimits& limits);  // validated
  const SafetyLimits& safety() const { return limits_; }
  const PolicyRunConfig& config() const { return config_; }
  Policy& policy() { return *policy_; }

 private:
  std::shared_ptr<Policy> policy_;
  PolicyRunConfig config_;
  SafetyLimits limits_;
};

// ---- VINN (Pari et al. 2021; paper Sec. IV-A) ----
// The memory: every demonstration frame's feature from the frozen retrieval encoder, each row
// tagged with (demo, step), and the action the demonstrator took at that step. At every step the
// live observation's feature retrieves the k nearest frames; with d_i the Euclidean distance of
// L2-normalised features (sqrt(2 - 2 cos_i)), the action is sum_i w_i a_i with
// w = softmax(-d / temperature): the paper's softmax(-distance) at temperature 1.
struct VinnConfig {
  int k = 5;                 // neighbours averaged (the paper sweeps k)
  double temperature = 1.0;  // of the softmax over -distance; 1 is the paper's
};

void ValidateVinnConfig(const VinnConfig& config);

// The frames' memory: features [N, D] (rows tagged with demos[row_demo] and the step), plus the
// action the demonstrator took at each row's frame. The rows cover the demonstrations' approach
// (from the episode's start pose to b^W, when recorded) and their trajectory (from b^W on).
struct FrameMemory {
  std::string source;  // the buffer directory (for messages)
  int image_height = 0, image_width = 0;
  std::string encoder_name, weights_hash;
  std::vector<Demo> demos;  // trajectory and identity (bottleneck unused)
  // Per row: the step relative to b^W: 0 .. T-1 the trajectory's, -A .. -1 the approach's (-1
  // the last approach step before b^W).
  std::vector<int> row_step;
  // Per row: the action at that frame (twist, gripper). Empty: VinnPolicy takes them from
  // demos[row's demo].trajectory at row_step (a memory of trajectory rows only).
  std::vector<Twist> row_twist;
  std::vector<double> row_gripper;
  std::unique_ptr<FeatureIndex> index;  // rows tagged with indices into demos
};

class VinnPolicy final : public Policy {
 public:
  // Throws std::invalid_argument naming the component and field: the encoder's name, hash,
  // dimension or image size against the memory's; a row whose step is outside its demo's
  // trajectory; demos of different dt.
  VinnPolicy(std::shared_ptr<Encoder> encoder, FrameMemory memory, VinnConfig config);

  PolicyAction Act(const RgbdImage& observation) override;
  int ImageHeight() const override { return memory_.image_height; }
  int ImageWidth() const override { return memory_.image_width; }
  double Dt() const override { return dt_; }
  std::string Name() const override;
  std::string Method() const override { return "vinn"; }
  const Demo* DemoAt(int demo) const override {
    return demo >= 0 && demo < static_cast<int>(memory_.demos.size())
               ? &memory_.demos[static_cast<std::size_t>(demo)]
               : nullptr;
  }
  const FrameMemory& memory() const { return memory_; }
  const VinnConfig& config() const { return config_; }

 private:
  std::shared_ptr<Encoder> encoder_;
  FrameMemory memory_;
  VinnConfig config_;
  double dt_ = 0.05;
  std::vector<float> query_;
  std::vector<SearchHit> hits_;
  std::vector<double> weights_;
};

// The buffer's frame features of (encoder_name, weights_hash) (MemoryBuffer::ReadFrameFeatures)
// and the trajectories of the demos they describe, into a FrameMemory with the configured index.
// Throws naming the buffer and what is missing: no frame features for this encoder (listing
// the keys there are, and how to extract them), no rows. The approach's features, when the
// buffer has them, become rows too, their actions the approach's twists and gripper commands.
// demos_per_object > 0 keeps the first N demonstrations of each object (the buffer's order;
// RuntimeConfig::demos_per_object); 0 keeps all.
FrameMemory LoadFrameMemory(const std::filesystem::path& buffer_dir,
                            const std::string& encoder_name, const std::string& weights_hash,
                            const IndexConfig& index = {}, int demos_per_object = 0);

// VINN from a buffer and an encoder export (models/<name>/): the encoder loaded by LibTorch,
// the buffer's frame features for its name and weights hash.
// A TorchScript policy export (models/<name>/, manifest kind "policy": BC) as a Policy: its
// image size and dt from the manifest, Method() its policy.method. Throws naming the manifest
// and field for another kind of model (an aligner or encoder given as a policy).
std::shared_ptr<Policy> LoadTorchPolicy(const std::filesystem::path& model_dir,
                                        int intra_op_threads = 0);

std::shared_ptr<VinnPolicy> LoadVinnPolicy(const std::filesystem::path& buffer_dir,
                                           const std::filesystem::path& encoder_dir,
                                           const VinnConfig& config, const IndexConfig& index = {},
                                           int intra_op_threads = 0, int demos_per_object = 0);

}  // namespace rarbot::runtime
