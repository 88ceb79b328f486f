// The structured record of one episode, written as one JSON line: what was retrieved, every
// alignment iteration's prediction and timings, and how the episode ended.
#pragma once

#include <cstdint>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <optional>
#include <string>
#include <vector>

#include "rarbot/geometry.h"
#include "rarbot/runtime/outcome.h"

namespace rarbot::runtime {

inline constexpr int kEpisodeRecordSchemaVersion = 1;
inline constexpr const char* kEpisodeRecordFormat = "rarbot.episode";

struct IterationRecord {
  int iteration = 0;
  int demo = -1;  // retrieved demonstration (index into the memory)
  float similarity = 0.0f;
  Pose4 predicted;  // d^E from the alignment network (from the registration when registration)
  Pose4 commanded;  // after gain and per-step clipping
  // What the driver says it executed after its own clipping (MoveResult::executed_pose: the
  // world target of the move), when it says.
  std::optional<Pose4> executed;
  bool registration = false;  // a refinement step (AlignConfig::refine), not the network's
  double correlation = 0.0;   // the registration's ECC correlation (registration steps only)
  double encode_ms = 0, retrieve_ms = 0, align_ms = 0, command_ms = 0;
};

// One control step of a closed-loop policy (policy.h; the baselines).
struct PolicyStepRecord {
  int step = 0;
  Twist twist;         // commanded, end-effector frame
  double gripper = 0;  // commanded
  // Retrieval-based policies (VINN): the nearest frame's demo, its step and similarity.
  int demo = -1;
  int demo_step = -1;
  float similarity = 0.0f;
  std::optional<Twist> executed;  // what the driver says it executed, when it says
  double observe_ms = 0, act_ms = 0, command_ms = 0;
};

struct EpisodeRecord {
  // "rar" (retrieval, alignment, replay) or the policy's method ("vinn", "bc", ...).
  std::string method = "rar";
  int episode = 0;
  std::string object;  // what the caller ran on (sim object name), may be empty
  std::uint64_t seed = 0;
  int demo = -1;  // demonstration finally replayed (or last retrieved)
  std::string demo_name;
  std::string demo_object;
  float similarity = 0.0f;
  std::vector<IterationRecord> iterations;
  bool aligned = false;
  std::string refinement;  // how the registration refinement ended ("" when it did not run)
  int replay_steps = 0;    // twists actually sent
  // Replayed twists the driver says it clipped (MoveResult::executed_twist differs from the
  // demonstration's by more than 1e-9), and the largest difference (m/s or rad/s).
  int replay_clipped_steps = 0;
  double replay_max_clip = 0.0;
  double align_s = 0.0;   // wall time
  double replay_s = 0.0;  // wall time
  // The same phases on the robot's clock (Robot::now(): simulated time in sim); their ratio to
  // the wall times is how much slower than real time the robot ran.
  double align_robot_s = 0.0;
  double replay_robot_s = 0.0;
  Outcome outcome = Outcome::kSuccess;
  std::string detail;
  nlohmann::json extra = nlohmann::json::object();  // caller-defined (e.g. task_success)
  // A policy's episode: one per step (replay_steps counts those sent; iterations is empty).
  std::vector<PolicyStepRecord> policy_steps;
};

nlohmann::json ToJson(const EpisodeRecord& record);
// Inverse of ToJson; throws std::invalid_argument naming the missing / wrong field.
EpisodeRecord EpisodeRecordFromJson(const nlohmann::json& j);

// Appends records to a JSON-lines file, one compact line per episode, flushed after each.
class EpisodeRecordWriter {
 public:
  // Throws std::runtime_error naming the path when it cannot be opened.
  explicit EpisodeRecordWriter(const std::filesystem::path& path, bool append = false);
  void Write(const EpisodeRecord& record);
  const std::filesystem::path& path() const { return path_; }

 private:
  std::filesystem::path path_;
  std::ofstream out_;
};

// Reads every record of a JSON-lines file (errors name the file and line).
std::vector<EpisodeRecord> ReadEpisodeRecords(const std::filesystem::path& path);

}  // namespace rarbot::runtime
