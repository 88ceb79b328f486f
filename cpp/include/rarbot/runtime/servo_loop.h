// The alignment phase of Algorithm 2: observe, retrieve, predict d = f(o_live, o_b), execute a
// clipped, gain-scaled d through Robot::move_by, until ||d_xyz|| < gamma and |d_theta| under a
// threshold (or ||d_xyz|| < gamma for rotation_settle_iterations in a row), or a limit is hit
// (each ending in a named Outcome); then, when asked, image registration refines the pose.
#pragma once

#include <memory>
#include <span>
#include <string>
#include <string_view>
#include <utility>
#include <vector>

#include "rarbot/robot.h"
#include "rarbot/runtime/episode_record.h"
#include "rarbot/runtime/interfaces.h"
#include "rarbot/runtime/memory.h"
#include "rarbot/runtime/object_height.h"
#include "rarbot/runtime/registration.h"
#include "rarbot/runtime/safety.h"

namespace rarbot::runtime {

// Retrieval by the robot's state. The wrist image alone cannot say whether a pour or a grasp
// is due when the held cup is out of view; the gripper can (Robot::gripper_state). Before
// similarity picks, retrieval keeps the demonstrations that started in the robot's state:
// kHolding compares holding / empty; kHoldingWidth also the fingers' width, within
// width_tolerance_m (a cup, a cap and a bread slice hold the fingers at different widths).
// A driver that cannot sense its gripper, or a state no demonstration started in, leaves
// retrieval unrestricted (the record says which).
enum class StateFilter { kOff, kHolding, kHoldingWidth };
// "off", "holding", "holding-width" (the rarbot-deploy --retrieval-state values).
std::string_view StateFilterName(StateFilter filter);
// Inverse of StateFilterName; throws std::invalid_argument listing the valid names.
StateFilter StateFilterFromName(std::string_view name);

struct StateRetrievalConfig {
  StateFilter filter = StateFilter::kHoldingWidth;
  double width_tolerance_m = 0.01;  // kHoldingWidth only
};

// One flag per demo: whether it may be retrieved in `state` (all true for kOff or an unknown
// state). A demo whose width is unknown matches any width. When no demo matches, all are
// allowed and *why (when given) says so; otherwise *why is left empty.
std::vector<bool> DemosInState(const std::vector<Demo>& demos, const GripperState& state,
                               const StateRetrievalConfig& config, std::string* why = nullptr);

// Alignment's height step (not in the paper). The network stops at the retrieved view's height,
// which it learnt from the table, so on an unseen object shorter or taller than the
// demonstration's the replayed descent closed the fingers above it or lower on it
// (docs/results.md, "Height that follows the object"). After the network's stop (and the
// refinement) this step moves along z by the bottleneck view's object top minus the live
// view's (FindObjectTop: depth alone, no camera model), so the replay starts as far above the
// live object's top as the demonstration started above its own. The move is clipped to
// max_shift_m (and not made under min_shift_m), and so that the demonstration's lowest point,
// replayed from there, stays floor_margin_m inside the workspace box. record.extra["height"] says
// what it measured and did.
struct HeightConfig {
  // On by default: on make demo's protocol (same buffer, models and placements) it took
  // 1.00 / 0.71 / 0.43 to 1.00 / 0.93 / 0.69 (train / intra / inter; docs/results.md).
  bool enabled = true;
  // A difference under this is left to the network (its stop rule allows 5 mm): on the
  // training objects, whose height the network knows, the measured differences were 0-3 mm, and
  // the close-bottle replay, seated to 4 mm, lost 3 of 10 to a 1.5 mm move (docs/alignment.md).
  double min_shift_m = 0.003;
  double max_shift_m = 0.10;
  double floor_margin_m = 0.002;
  ObjectTopConfig top;
};

struct AlignConfig {
  // Fraction of the predicted displacement executed per step. Below 1 it damps the network's
  // noise near the bottleneck, where the stop rule is decided: on the make-demo protocol, 0.7
  // against 1.0 converged 188 vs 159 of 250 unseen-object episodes (success 0.56 vs 0.46
  // intra-class, 0.24 vs 0.25 inter-class; training objects 0.86 vs 0.88).
  double gain = 0.7;
  double max_step_m = 0.05;           // per-step clipping of the translation
  double max_step_rad = 0.35;         // per-step clipping of the rotation
  double stop_translation_m = 5e-3;   // gamma of Algorithm 2
  double stop_rotation_rad = 0.0349;  // 2 degrees
  // After this many iterations in a row with ||d_xyz|| < stop_translation_m, stop whatever
  // |d_theta| (0: never; both thresholds required). Each of them turned the arm by gain * d_theta,
  // so a rotation the image shows has been corrected; one it cannot show (a can turned about its
  // axis, where the prediction stays at the network's small bias) blocked convergence until
  // max_iterations: 45 of 350 episodes of a make-demo run, cans among them, with a constant
  // 2.5 degree prediction.
  int rotation_settle_iterations = 3;
  int max_iterations = 30;
  double time_limit_s = 60.0;  // on the robot's clock (Robot::now(): simulated time in sim)
  bool retrieve_every_iteration = true;  // Algorithm 2 retrieves every iteration; false: once
  // After the network's stop, refine by registering the live view to the bottleneck image
  // (registration.h; off unless refine.enabled). Its steps count toward max_iterations and the
  // time limit; a registration that is not trusted ends the refinement where the network left
  // the arm, still kAligned.
  RegistrationConfig refine;
  // Which demonstrations retrieval may pick, by the robot's gripper state (above).
  StateRetrievalConfig state;
  // The object-height step after the stop (above).
  HeightConfig height;
};

// Throws std::invalid_argument naming the field.
void ValidateAlignConfig(const AlignConfig& config);

class ServoLoop {
 public:
  // References must outlive the loop. Scratch memory is allocated here, not per step.
  // A non-goal-conditioned aligner (AlignmentPredictor::GoalConditioned() false) retrieves
  // nothing (the encoder and index are unused) and cannot refine (the registration needs a
  // goal image): config.refine.enabled with it is refused (std::invalid_argument naming both).
  // The height step needs a goal image too: without one (no goal demo) it does not run.
  ServoLoop(Encoder& encoder, FeatureIndex& index, const std::vector<Demo>& demos,
            AlignmentPredictor& aligner, AlignConfig config, SafetyLimits limits);
  // Without retrieval: a non-goal-conditioned aligner, or oracle goals only (Run's goal_demo).
  ServoLoop(const std::vector<Demo>& demos, AlignmentPredictor& aligner, AlignConfig config,
            SafetyLimits limits);

  // Runs the alignment phase on the robot; fills record.iterations / demo / similarity.
  // goal_demo >= 0 (an index into demos): the oracle goal, that demo's bottleneck, with no
  // retrieval (similarity 0). A non-goal-conditioned aligner is given an empty goal image and
  // retrieves nothing (record.demo stays goal_demo: -1 without one).
  // Returns kAligned on convergence, a failure Outcome otherwise (the robot is NOT stopped here;
  // the caller decides). Never throws for model or robot errors (they become Outcomes).
  Status Run(Robot& robot, EpisodeRecord& record, int goal_demo = -1);

  // Whether Run can retrieve (the loop has an encoder and an index).
  bool retrieves() const { return encoder_ != nullptr; }

  const AlignConfig& config() const { return config_; }

 private:
  // Checks and executes one step (workspace, move_by, watchdog); appends ir to the record.
  Status Execute(Robot& robot, const Pose4& step, double robot_t0, IterationRecord& ir,
                 EpisodeRecord& record);
  // The registration steps after the network's stop, on demonstration `demo`'s bottleneck.
  Status Refine(Robot& robot, int demo, int first_iteration, double start, EpisodeRecord& record);
  // The height step after the stop, on demonstration `demo`'s bottleneck and trajectory.
  Status FollowHeight(Robot& robot, int demo, EpisodeRecord& record);

  Encoder* encoder_ = nullptr;  // both null: no retrieval
  FeatureIndex* index_ = nullptr;
  const std::vector<Demo>& demos_;
  AlignmentPredictor& aligner_;
  AlignConfig config_;
  SafetyLimits limits_;
  // The index this episode searches: the full one, or the rows of the demos that start in
  // the robot's state (built once per distinct set, then kept). Fills record.extra.
  Status IndexForState(Robot& robot, EpisodeRecord& record, FeatureIndex*& index);

  std::vector<float> feature_;
  std::vector<SearchHit> hits_;
  std::vector<std::pair<std::vector<bool>, std::unique_ptr<FeatureIndex>>> state_indexes_;
};

}  // namespace rarbot::runtime
