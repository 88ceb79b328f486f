// What the runtime holds of a memory buffer: per demonstration the bottleneck observation and
// the trajectory to replay, plus the retrieval index over the observation features (each row
// tagged with its demonstration).
#pragma once

#include <cstdint>
#include <limits>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "rarbot/geometry.h"
#include "rarbot/image.h"
#include "rarbot/runtime/feature_index.h"

namespace rarbot::runtime {

struct DemoTrajectory {
  double dt = 0.0;              // seconds per step
  std::vector<Twist> twist;     // end-effector frame, one per step
  std::vector<double> gripper;  // command in [0, 1], one per step
};

struct Demo {
  std::string name;  // e.g. demo_00003
  std::string object_id;
  std::string object_class;
  std::string task;
  std::string split;
  Pose4 bottleneck_pose;  // b^W at recording time (for records only; alignment is visual)
  RgbdImage bottleneck;   // o_b
  // The object's rotational symmetry (buffer attribute rotational_symmetry; 1 when absent):
  // 0 (looks the same turned by any angle) makes the registration refinement translate only.
  int rotational_symmetry = 1;
  // The procedural catalog's seed the demo's object came from (buffer attribute catalog_seed;
  // none for a user object or a buffer collected before it was recorded).
  std::optional<std::uint64_t> catalog_seed;
  DemoTrajectory trajectory;
  // The gripper at the bottleneck, where the replay starts (attributes start_holding and
  // start_gripper_width_m, as the robot sensed them at recording). A buffer without them:
  // holding when the trajectory's first gripper command is >= 0.5 (a demonstration that
  // starts closed starts on something), width unknown (NaN).
  bool start_holding = false;
  double start_width_m = std::numeric_limits<double>::quiet_NaN();
  bool start_state_recorded = false;  // from the attributes, not inferred
};

struct Memory {
  std::string source;  // the buffer directory (for messages)
  int image_height = 0;
  int image_width = 0;
  std::string encoder_name;
  std::string weights_hash;
  std::vector<Demo> demos;
  std::unique_ptr<FeatureIndex> index;  // rows tagged with indices into demos
  // Demos of the buffer without features of this encoder, left out of `demos` and the index
  // (only with IndexConfig::allow_demos_without_features; LoadMemory refuses them otherwise).
  std::vector<std::string> demos_without_features;
};

// Throws std::invalid_argument naming the demo and field when the memory is inconsistent:
// no demos, no index, bottleneck size != image size, trajectory lengths differ, dt <= 0,
// non-finite twists, gripper outside [0, 1].
void ValidateMemory(const Memory& memory);

// The memory restriction "the first N demonstrations of each object" (RuntimeConfig::
// demos_per_object): for each demo (object ids in the buffer's order) whether it is among the
// first `per_object` of its object; per_object = 0 keeps all. Throws std::invalid_argument for
// per_object < 0.
std::vector<bool> FirstDemosPerObject(const std::vector<std::string>& object_ids, int per_object);

// Deployment on the procedural catalog generated from `catalog_seed`: throws
// std::invalid_argument naming the first demo collected on another seed (under it, the object
// of the same name is another object). Demos that recorded no seed are not checked.
void CheckCatalogSeed(const Memory& memory, std::uint64_t catalog_seed);

}  // namespace rarbot::runtime
