#include "rarbot/runtime/servo_loop.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <optional>
#include <stdexcept>
#include <string>

namespace rarbot::runtime {
namespace {

using Clock = std::chrono::steady_clock;
double Ms(Clock::time_point a, Clock::time_point b) {
  return std::chrono::duration<double, std::milli>(b - a).count();
}

// The robot's observation, checked like every observation the runtime takes (CheckObservation:
// consistent sizes, finite depth >= 0). An image that fails the check, or that the driver itself
// refuses as invalid (std::invalid_argument: a remote image with NaN depth), becomes
// kObservationInvalid; a driver that throws otherwise kRobotFailure; one past its deadline
// (the call guard) kWatchdog.
Status Observe(Robot& robot, RgbdImage& live) {
  try {
    live = robot.observe();
    CheckObservation(live, "robot observe()");
  } catch (const RobotCallTimeout& e) {
    return Status::Fail(Outcome::kWatchdog, std::string("observe() timed out: ") + e.what());
  } catch (const std::invalid_argument& e) {
    return Status::Fail(Outcome::kObservationInvalid,
                        std::string("invalid observation: ") + e.what());
  } catch (const std::exception& e) {
    return Status::Fail(Outcome::kRobotFailure, std::string("observe() threw: ") + e.what());
  }
  return Status::Ok();
}

}  // namespace

std::string_view StateFilterName(StateFilter filter) {
  switch (filter) {
    case StateFilter::kOff:
      return "off";
    case StateFilter::kHolding:
      return "holding";
    case StateFilter::kHoldingWidth:
      return "holding-width";
  }
  return "?";
}

StateFilter StateFilterFromName(std::string_view name) {
  for (StateFilter f : {StateFilter::kOff, StateFilter::kHolding, StateFilter::kHoldingWidth})
    if (StateFilterName(f) == name) return f;
  throw std::invalid_argument("retrieval state filter '" + std::string(name) +
                              "' (expected off, holding or holding-width)");
}

std::vector<bool> DemosInState(const std::vector<Demo>& demos, const GripperState& state,
                               const StateRetrievalConfig& config, std::string* why) {
  std::vector<bool> keep(demos.size(), true);
  if (why) why->clear();
  if (config.filter == StateFilter::kOff || !state.known) return keep;
  const bool widths =
      config.filter == StateFilter::kHoldingWidth && state.holding && std::isfinite(state.width_m);
  bool any = false;
  for (std::size_t i = 0; i < demos.size(); ++i) {
    const Demo& d = demos[i];
    bool ok = d.start_holding == state.holding;
    if (ok && widths && std::isfinite(d.start_width_m))
      ok = std::abs(d.start_width_m - state.width_m) <= config.width_tolerance_m;
    keep[i] = ok;
    any = any || ok;
  }
  if (!any) {
    std::fill(keep.begin(), keep.end(), true);
    if (why)
      *why = std::string("no demonstration starts ") +
             (state.holding ? "holding something" : "with empty fingers") +
             (widths ? " at width " + std::to_string(state.width_m) + " m" : "") +
             ": retrieval over all of them";
  }
  return keep;
}

void ValidateAlignConfig(const AlignConfig& c) {
  auto check = [](bool ok, const char* field, double v, const char* expected) {
    if (!ok)
      throw std::invalid_argument(std::string("AlignConfig.") + field + " = " + std::to_string(v) +
                                  " (expected " + expected + ")");
  };
  check(c.gain > 0 && c.gain <= 1.0, "gain", c.gain, "in (0, 1]");
  check(c.max_step_m > 0, "max_step_m", c.max_step_m, "> 0");
  check(c.max_step_rad > 0, "max_step_rad", c.max_step_rad, "> 0");
  check(c.stop_translation_m > 0, "stop_translation_m", c.stop_translation_m, "> 0");
  check(c.stop_rotation_rad > 0, "stop_rotation_rad", c.stop_rotation_rad, "> 0");
  check(c.max_iterations >= 1, "max_iterations", c.max_iterations, ">= 1");
  check(c.rotation_settle_iterations >= 0, "rotation_settle_iterations",
        c.rotation_settle_iterations, ">= 0");
  check(c.time_limit_s > 0, "time_limit_s", c.time_limit_s, "> 0");
  check(c.state.width_tolerance_m >= 0 && std::isfinite(c.state.width_tolerance_m),
        "state.width_tolerance_m", c.state.width_tolerance_m, ">= 0, finite");
  ValidateRegistrationConfig(c.refine);
  check(c.height.max_shift_m >= 0 && std::isfinite(c.height.max_shift_m), "height.max_shift_m",
        c.height.max_shift_m, ">= 0, finite");
  check(c.height.min_shift_m >= 0 && std::isfinite(c.height.min_shift_m), "height.min_shift_m",
        c.height.min_shift_m, ">= 0, finite");
  check(c.height.floor_margin_m >= 0 && std::isfinite(c.height.floor_margin_m),
        "height.floor_margin_m", c.height.floor_margin_m, ">= 0, finite");
  check(c.height.top.min_above_table_m > 0 && std::isfinite(c.height.top.min_above_table_m),
        "height.top.min_above_table_m", c.height.top.min_above_table_m, "> 0, finite");
  check(c.height.top.percentile >= 0 && c.height.top.percentile <= 1, "height.top.percentile",
        c.height.top.percentile, "in [0, 1]");
  check(c.height.top.min_pixels >= 1, "height.top.min_pixels", c.height.top.min_pixels, ">= 1");
}

ServoLoop::ServoLoop(const std::vector<Demo>& demos, AlignmentPredictor& aligner,
                     AlignConfig config, SafetyLimits limits)
    : demos_(demos), aligner_(aligner), config_(config), limits_(limits) {
  ValidateAlignConfig(config_);
  ValidateLimits(limits_);
  if (config_.refine.enabled && !aligner_.GoalConditioned())
    throw std::invalid_argument(
        "AlignConfig.refine.enabled = true with alignment model " + aligner_.Name() +
        " (goal_conditioned false): the refinement registers the live view to the goal image, "
        "which a non-goal-conditioned aligner has none of (expected refine.enabled = false)");
}

ServoLoop::ServoLoop(Encoder& encoder, FeatureIndex& index, const std::vector<Demo>& demos,
                     AlignmentPredictor& aligner, AlignConfig config, SafetyLimits limits)
    : ServoLoop(demos, aligner, config, limits) {
  if (encoder.Dim() != index.Dim())
    throw std::invalid_argument("ServoLoop: encoder dim " + std::to_string(encoder.Dim()) +
                                " != feature index dim " + std::to_string(index.Dim()));
  encoder_ = &encoder;
  index_ = &index;
  feature_.resize(static_cast<std::size_t>(encoder.Dim()));
  hits_.resize(1);
}

Status ServoLoop::IndexForState(Robot& robot, EpisodeRecord& record, FeatureIndex*& index) {
  index = index_;
  if (config_.state.filter == StateFilter::kOff) return Status::Ok();
  GripperState state;
  try {
    state = robot.gripper_state();
  } catch (const RobotCallTimeout& e) {
    return Status::Fail(Outcome::kWatchdog, std::string("gripper_state() timed out: ") + e.what());
  } catch (const std::exception& e) {
    return Status::Fail(Outcome::kRobotFailure, std::string("gripper_state() threw: ") + e.what());
  }
  std::string why;
  const std::vector<bool> keep = DemosInState(demos_, state, config_.state, &why);
  const auto kept = std::count(keep.begin(), keep.end(), true);
  nlohmann::json j = {{"filter", StateFilterName(config_.state.filter)},
                      {"known", state.known},
                      {"demos", kept},
                      {"of", demos_.size()}};
  if (state.known) {
    j["holding"] = state.holding;
    if (std::isfinite(state.width_m)) j["width_m"] = state.width_m;
  }
  if (!why.empty()) j["note"] = why;
  record.extra["retrieval_state"] = std::move(j);
  if (kept == static_cast<std::ptrdiff_t>(demos_.size())) return Status::Ok();
  for (auto& [mask, sub] : state_indexes_)
    if (mask == keep) {
      index = sub.get();
      return Status::Ok();
    }
  try {
    state_indexes_.emplace_back(keep, index_->Subset(keep));
  } catch (const std::exception& e) {
    return Status::Fail(
        Outcome::kModelError,
        std::string("retrieval restricted to the robot's state threw: ") + e.what());
  }
  index = state_indexes_.back().second.get();
  return Status::Ok();
}

Status ServoLoop::Run(Robot& robot, EpisodeRecord& record, int goal_demo) {
  if (goal_demo >= static_cast<int>(demos_.size()))
    throw std::invalid_argument("ServoLoop::Run: goal_demo " + std::to_string(goal_demo) + " of " +
                                std::to_string(demos_.size()) + " demonstrations");
  const bool goal_conditioned = aligner_.GoalConditioned();
  if (goal_conditioned && goal_demo < 0 && !retrieves())
    throw std::invalid_argument(
        "ServoLoop::Run: a goal-conditioned aligner without retrieval needs an oracle goal");
  const RgbdImage no_goal;  // what a non-goal-conditioned aligner is given
  record.iterations.clear();
  record.iterations.reserve(static_cast<std::size_t>(config_.max_iterations));
  // Wall time for the per-phase timings in the record; the robot's clock for the limits.
  double start = 0.0;
  if (Status s = ReadRobotClock(robot, start); !s.ok()) return s;
  // The oracle goal, else what retrieval finds (nothing for a non-goal-conditioned aligner).
  const bool retrieve = goal_demo < 0 && goal_conditioned;
  // The gripper does not change during alignment: one index for the whole phase.
  FeatureIndex* index = index_;
  if (retrieve)
    if (Status s = IndexForState(robot, record, index); !s.ok()) return s;
  int demo = goal_demo;
  float similarity = 0.0f;
  int translated_in_a_row = 0;  // iterations in a row within stop_translation_m
  for (int it = 0; it < config_.max_iterations; ++it) {
    if (InterruptRequested())
      return Status::Fail(Outcome::kInterrupted,
                          "interrupted during alignment, iteration " + std::to_string(it));
    double robot_t0 = 0.0;
    if (Status s = ReadRobotClock(robot, robot_t0); !s.ok()) return s;
    if (robot_t0 - start > config_.time_limit_s)
      return Status::Fail(Outcome::kAlignTimeLimit,
                          "alignment did not converge within time_limit_s = " +
                              std::to_string(config_.time_limit_s) + " s of robot time (" +
                              std::to_string(it) + " iterations)");
    IterationRecord ir;
    ir.iteration = it;
    const auto t0 = Clock::now();
    RgbdImage live;
    if (Status s = Observe(robot, live); !s.ok()) return s;
    if (live.height != aligner_.ImageHeight() || live.width != aligner_.ImageWidth() ||
        live.rgb.size() != static_cast<std::size_t>(live.height) * live.width * 3 ||
        live.depth.size() != static_cast<std::size_t>(live.height) * live.width) {
      return Status::Fail(Outcome::kObservationInvalid,
                          "observation is " + std::to_string(live.height) + "x" +
                              std::to_string(live.width) + " with " +
                              std::to_string(live.rgb.size()) + " rgb bytes and " +
                              std::to_string(live.depth.size()) + " depth values (expected " +
                              std::to_string(aligner_.ImageHeight()) + "x" +
                              std::to_string(aligner_.ImageWidth()) + ", HWC)");
    }
    // Retrieve: every iteration (Algorithm 2) or once.
    auto t1 = Clock::now();
    auto t2 = t1;
    if (retrieve && (config_.retrieve_every_iteration || demo < 0)) {
      try {
        encoder_->Encode(live, feature_);
      } catch (const std::exception& e) {
        return Status::Fail(Outcome::kModelError, std::string("encoder threw: ") + e.what());
      }
      t1 = Clock::now();
      for (float f : feature_)
        if (!std::isfinite(f))
          return Status::Fail(
              Outcome::kNonFiniteOutput,
              "encoder output is not finite (iteration " + std::to_string(it) + ")");
      int n = 0;
      try {
        n = index->Search(feature_, 1, hits_);
      } catch (const std::exception& e) {
        return Status::Fail(Outcome::kModelError, std::string("retrieval threw: ") + e.what());
      }
      t2 = Clock::now();
      if (n < 1 || hits_[0].demo < 0 || hits_[0].demo >= static_cast<int>(demos_.size()))
        return Status::Fail(Outcome::kModelError,
                            "retrieval returned no valid demonstration (row " +
                                std::to_string(hits_[0].row) + " -> demo " +
                                std::to_string(hits_[0].demo) + ")");
      demo = hits_[0].demo;
      similarity = hits_[0].score;
    }
    record.demo = demo;
    record.similarity = similarity;
    ir.demo = demo;
    ir.similarity = similarity;
    ir.encode_ms = Ms(t0, t1);
    ir.retrieve_ms = Ms(t1, t2);

    Pose4 d;
    try {
      d = aligner_.Predict(
          live, goal_conditioned ? demos_[static_cast<std::size_t>(demo)].bottleneck : no_goal);
    } catch (const std::exception& e) {
      return Status::Fail(Outcome::kModelError, std::string("alignment model threw: ") + e.what());
    }
    const auto t3 = Clock::now();
    ir.align_ms = Ms(t2, t3);
    ir.predicted = d;
    if (Status s = CheckFinite(d, "alignment output"); !s.ok()) {
      record.iterations.push_back(ir);
      return s;
    }
    const bool translated =
        std::sqrt(d.x * d.x + d.y * d.y + d.z * d.z) < config_.stop_translation_m;
    translated_in_a_row = translated ? translated_in_a_row + 1 : 0;
    const bool settled = config_.rotation_settle_iterations > 0 &&
                         translated_in_a_row >= config_.rotation_settle_iterations;
    const bool converged = translated && (std::abs(d.theta) < config_.stop_rotation_rad || settled);
    Pose4 step = ClipStep(
        {config_.gain * d.x, config_.gain * d.y, config_.gain * d.z, config_.gain * d.theta},
        config_.max_step_m, config_.max_step_rad);
    ir.commanded = step;
    if (Status s = Execute(robot, step, robot_t0, ir, record); !s.ok()) return s;
    if (converged) {
      if (demo < 0) return Status::Ok(Outcome::kAligned);
      if (config_.refine.enabled)
        if (Status r = Refine(robot, demo, it + 1, start, record); r.outcome != Outcome::kAligned)
          return r;
      if (config_.height.enabled) return FollowHeight(robot, demo, record);
      return Status::Ok(Outcome::kAligned);
    }
  }
  return Status::Fail(Outcome::kAlignMaxIterations,
                      "alignment did not converge within max_iterations = " +
                          std::to_string(config_.max_iterations));
}

Status ServoLoop::Execute(Robot& robot, const Pose4& step, double robot_t0, IterationRecord& ir,
                          EpisodeRecord& record) {
  const auto t3 = Clock::now();
  try {
    const Pose4 here = robot.ee_pose();
    if (Status s = CheckFinite(here, "robot ee_pose"); !s.ok()) {
      record.iterations.push_back(ir);
      return Status::Fail(Outcome::kRobotFailure, s.detail);
    }
    if (Status s = CheckWorkspace(limits_, ApplyDisplacement(here, step).Translation(),
                                  "alignment target");
        !s.ok()) {
      record.iterations.push_back(ir);
      return s;
    }
    const MoveResult r = robot.move_by(step);
    ir.command_ms = Ms(t3, Clock::now());
    ir.executed = r.executed_pose;
    record.iterations.push_back(ir);
    if (r.timed_out) return Status::Fail(Outcome::kWatchdog, "move_by timed out: " + r.reason);
    if (!r.ok) return Status::Fail(Outcome::kRobotFailure, "move_by failed: " + r.reason);
    double robot_t1 = 0.0;
    if (Status s = ReadRobotClock(robot, robot_t1); !s.ok()) return s;
    return CheckWatchdog(limits_, robot_t1 - robot_t0, "alignment iteration");
  } catch (const RobotCallTimeout& e) {  // ee_pose past its deadline
    record.iterations.push_back(ir);
    return Status::Fail(Outcome::kWatchdog, std::string("robot call timed out: ") + e.what());
  } catch (const std::exception& e) {
    record.iterations.push_back(ir);
    return Status::Fail(Outcome::kRobotFailure, std::string("robot threw: ") + e.what());
  }
}

Status ServoLoop::Refine(Robot& robot, int demo, int first_iteration, double start,
                         EpisodeRecord& record) {
  const RegistrationConfig& rc = config_.refine;
  const Demo& d = demos_[static_cast<std::size_t>(demo)];
  const bool rotate = d.rotational_symmetry != 0;
  Pose4 moved;  // the refinement's steps so far, in the yaw frame where the network stopped
  for (int k = 0; k < rc.max_iterations; ++k) {
    const int it = first_iteration + k;
    if (it >= config_.max_iterations) {
      record.refinement = "stopped at max_iterations";
      return Status::Ok(Outcome::kAligned);
    }
    if (InterruptRequested())
      return Status::Fail(Outcome::kInterrupted,
                          "interrupted during refinement, iteration " + std::to_string(it));
    double robot_t0 = 0.0;
    if (Status s = ReadRobotClock(robot, robot_t0); !s.ok()) return s;
    if (robot_t0 - start > config_.time_limit_s) {
      record.refinement = "stopped at time_limit_s";
      return Status::Ok(Outcome::kAligned);
    }
    IterationRecord ir;
    ir.iteration = it;
    ir.demo = demo;
    ir.similarity = record.similarity;
    ir.registration = true;
    const auto t0 = Clock::now();
    RgbdImage live;
    if (Status s = Observe(robot, live); !s.ok()) return s;
    Registration reg;
    try {
      reg = RegisterToGoal(live, d.bottleneck, rc, rotate);
    } catch (const std::exception& e) {  // not an observation (CheckObservation)
      return Status::Fail(Outcome::kObservationInvalid,
                          std::string("registration refused the observation: ") + e.what());
    }
    ir.align_ms = Ms(t0, Clock::now());
    ir.correlation = reg.correlation;
    if (!reg.ok) {                      // not trusted: the network's pose stands
      record.iterations.push_back(ir);  // observed and registered, nothing executed
      record.refinement =
          "registration not trusted at step " + std::to_string(k) + ": " + reg.reason;
      return Status::Ok(Outcome::kAligned);
    }
    ir.predicted = reg.displacement;
    const Pose4& r = reg.displacement;
    if (r.Translation().norm() < rc.stop_translation_m &&
        std::abs(r.theta) < rc.stop_rotation_rad) {
      record.iterations.push_back(ir);  // observed and registered, nothing to execute
      record.refinement = "converged after " + std::to_string(k) + " steps";
      return Status::Ok(Outcome::kAligned);
    }
    ir.commanded = ClipStep({rc.gain * r.x, rc.gain * r.y, rc.gain * r.z, rc.gain * r.theta},
                            config_.max_step_m, config_.max_step_rad);
    // The trust limits bound the whole refinement too: step by step, a registration locked on
    // the wrong part of an object (a mug's body, its handle elsewhere) would walk away.
    const Pose4 next = ApplyDisplacement(moved, ir.commanded);
    if (next.Translation().norm() > rc.max_translation_m ||
        std::abs(next.theta) > rc.max_rotation_rad) {
      ir.commanded = {};  // not executed
      record.iterations.push_back(ir);
      record.refinement = "stopped at step " + std::to_string(k) +
                          ": the refinement would leave max_translation_m / max_rotation_rad of "
                          "where the network stopped";
      return Status::Ok(Outcome::kAligned);
    }
    if (Status s = Execute(robot, ir.commanded, robot_t0, ir, record); !s.ok()) return s;
    moved = next;
  }
  record.refinement = "stopped at refine.max_iterations";
  return Status::Ok(Outcome::kAligned);
}

Status ServoLoop::FollowHeight(Robot& robot, int demo, EpisodeRecord& record) {
  const HeightConfig& hc = config_.height;
  const Demo& d = demos_[static_cast<std::size_t>(demo)];
  nlohmann::json j = {{"shift_m", 0.0}};
  auto done = [&](std::string note) {
    if (!note.empty()) j["note"] = std::move(note);
    record.extra["height"] = std::move(j);
    return Status::Ok(Outcome::kAligned);
  };
  RgbdImage live;
  if (Status s = Observe(robot, live); !s.ok()) return s;
  std::optional<ObjectTop> live_top, goal_top;
  try {
    live_top = FindObjectTop(live, hc.top);
    goal_top = FindObjectTop(d.bottleneck, hc.top);
  } catch (const std::exception& e) {  // not an observation
    return Status::Fail(Outcome::kObservationInvalid,
                        std::string("height step refused the observation: ") + e.what());
  }
  if (!live_top) return done("no object above the table in the live view: height kept");
  if (!goal_top) return done("no object above the table in the bottleneck view: height kept");
  j["live_top_depth_m"] = live_top->top_depth_m;
  j["goal_top_depth_m"] = goal_top->top_depth_m;
  // z up: a live top farther than the goal's (a shorter object) moves the hand down.
  const double wanted = static_cast<double>(goal_top->top_depth_m) - live_top->top_depth_m;
  j["wanted_m"] = wanted;
  if (std::abs(wanted) < hc.min_shift_m) return done("within min_shift_m: height kept");
  double dz = std::clamp(wanted, -hc.max_shift_m, hc.max_shift_m);
  try {
    const Pose4 here = robot.ee_pose();
    if (Status s = CheckFinite(here, "robot ee_pose"); !s.ok())
      return Status::Fail(Outcome::kRobotFailure, s.detail);
    // The replay's lowest and highest points relative to where it starts, integrated as Replay
    // integrates it: the shifted replay has to stay inside the box.
    SE3 pose = EndEffectorToSE3(here);
    double lowest = 0.0, highest = 0.0;
    for (const Twist& t : d.trajectory.twist) {
      pose = IntegrateTwist(pose, t, d.trajectory.dt);
      lowest = std::min(lowest, pose.translation().z() - here.z);
      highest = std::max(highest, pose.translation().z() - here.z);
    }
    const double floor = limits_.workspace_min.z() + hc.floor_margin_m - here.z - lowest;
    const double ceiling = limits_.workspace_max.z() - hc.floor_margin_m - here.z - highest;
    // Never further out than the replay already goes: a bound the unshifted replay breaks
    // allows no shift towards it (Replay then refuses the step, as it would have).
    dz = std::max(dz, std::min(floor, 0.0));
    dz = std::min(dz, std::max(ceiling, 0.0));
    if (dz != wanted) j["clipped"] = true;
    j["shift_m"] = dz;
    if (dz == 0.0) return done("");
    const MoveResult r = robot.move_by({0.0, 0.0, dz, 0.0});
    if (r.timed_out) return Status::Fail(Outcome::kWatchdog, "height step timed out: " + r.reason);
    if (!r.ok) return Status::Fail(Outcome::kRobotFailure, "height step failed: " + r.reason);
  } catch (const RobotCallTimeout& e) {
    return Status::Fail(Outcome::kWatchdog, std::string("robot call timed out: ") + e.what());
  } catch (const std::exception& e) {
    return Status::Fail(Outcome::kRobotFailure, std::string("robot threw: ") + e.what());
  }
  return done("");
}

}  // namespace rarbot::runtime
