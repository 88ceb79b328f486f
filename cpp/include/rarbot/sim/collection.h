// Self-supervised data collection (paper Algorithm 1) in simulation: from the bottleneck b^W
// the wrist camera visits I random poses p_i, each observation is labelled with
// d^E_i = DisplacementInEndEffector(p_i, b^W), the robot returns to b^W, the scripted expert
// demonstrates the task, and everything becomes one rarbot::Demonstration for the buffer.
//
// Speed: the visited poses are reached by setting the gripper pose directly and updating the
// kinematics only (no physics step, no slow blocking motion): the labels are exact by
// construction, the object cannot be disturbed, and the held object (and pour particles) are
// carried rigidly with the gripper so it appears in every image. The full physics state is
// restored afterwards and the object pose is checked against its pose before collection
// (drift above max_object_drift fails with a clear error).
#pragma once

#include <cstdint>
#include <filesystem>
#include <functional>
#include <string>
#include <vector>

#include "rarbot/buffer.h"
#include "rarbot/collection_poses.h"
#include "rarbot/sim/catalog.h"
#include "rarbot/sim/demonstrator.h"
#include "rarbot/sim/renderer.h"
#include "rarbot/sim/world.h"

namespace rarbot::sim {

using rarbot::PoseSampler;  // rarbot/collection_poses.h

struct CollectionConfig {
  int observations = 1000;  // I
  std::uint64_t seed = 0;   // object placement and visited poses
  PoseSampler sampler;
  double max_object_drift = 0.002;  // m
  double demo_settle = 0.5;         // s of physics after the demonstration
  // Store the wrist observation before each demonstration step (trajectory/rgb, depth: what
  // the baselines BC and VINN learn from). Rendering reads the state only: the poses, the
  // observations and the trajectory are the same with or without.
  bool record_frames = true;
  // Also record the approach (Demonstration::approach_*): the demonstrator's path from the
  // episode's start pose to b^W, as twists at the demonstration's dt with a wrist frame before
  // each step (RecordApproach). Only with record_frames. It is recorded in a rehearsal from the
  // state right after the reset, which is then restored: the bottleneck, the observations, the
  // trajectory, its frames and the outcome are byte-identical with and without it.
  bool record_approach = true;
  // CollectToBuffer: demonstrations per object, each at its own placement (placement 0 .. N-1).
  int demos_per_object = 1;
  // CollectObject: which placement to collect at. Placement 0 is the reset with `seed` (what a
  // one-per-object collection writes); placement k > 0 resets with PlacementSeed(seed, k), and
  // its observation poses are drawn from that seed too. Recorded as placement_index.
  int placement = 0;
};

// The seed of an object's placement k (k = 0: `seed` itself; k > 0: a SplitMix64 mix of both,
// so the placements of neighbouring seeds do not overlap).
std::uint64_t PlacementSeed(std::uint64_t seed, int placement);

// The world's sampling region: the table (minus the sampler's margin), up to max_height above it,
// the wrist camera's geometry.
SamplingRegion CollectionRegion(const World& world, const PoseSampler& sampler = {});
// Draws I poses for bottleneck b (deterministic from seed), inside the world's workspace.
std::vector<Pose4> SamplePoses(const World& world, const Pose4& bottleneck, int count,
                               std::uint64_t seed, const PoseSampler& sampler = {});

// Progress callback: (observations done, observations total).
using CollectionProgress = std::function<void(int, int)>;

struct CollectionResult {
  Demonstration demo;           // ready for MemoryBuffer::Append
  TaskStatus status;            // outcome of the demonstration
  double collect_seconds = 0;   // wall time of the observation loop
  double demo_seconds = 0;      // wall time of the demonstration (with its frames' renders)
  double approach_seconds = 0;  // wall time of the approach's rehearsal (0 when not recorded)
};

// Runs Algorithm 1 for one object (throws std::runtime_error on drift, a failed motion or a
// failed demonstration, naming the object).
CollectionResult CollectObject(const ObjectSpec& object, const CollectionConfig& config,
                               const CollectionProgress& progress = {});

// Collects every object and appends config.demos_per_object demonstrations each (placements
// 0 .. N-1, consecutively per object) to the buffer at `buffer_dir` (created when missing).
// Returns the demo names written.
std::vector<std::string> CollectToBuffer(
    const std::vector<ObjectSpec>& objects, const std::filesystem::path& buffer_dir,
    const CollectionConfig& config,
    const std::function<void(const std::string&, int, int)>& progress = {});

}  // namespace rarbot::sim
