// Test fixtures for the runtime: a kinematic robot that really moves (exactly, or with a
// systematic under-shoot) and renders a synthetic observation that encodes its pose and the
// object in view, plus the analytic models that read those observations.
#pragma once

#include <chrono>
#include <cmath>
#include <optional>
#include <stdexcept>
#include <thread>
#include <vector>

#include "rarbot/robot.h"
#include "rarbot/runtime/interfaces.h"
#include "rarbot/runtime/memory.h"

namespace rarbot::runtime::testing {

inline constexpr int kSize = 8;
inline constexpr float kOffset = 10.0f;  // depth must be >= 0: pose components are offset

// Pose (x, y, z, theta) in depth[0..3] (+ offset), object id + 1 in depth[4].
inline RgbdImage EncodeView(const Pose4& pose, int object) {
  RgbdImage img(kSize, kSize);
  for (auto& d : img.depth) d = 0.5f;
  img.depth[0] = static_cast<float>(pose.x) + kOffset;
  img.depth[1] = static_cast<float>(pose.y) + kOffset;
  img.depth[2] = static_cast<float>(pose.z) + kOffset;
  img.depth[3] = static_cast<float>(pose.theta) + kOffset;
  img.depth[4] = static_cast<float>(object + 1);
  return img;
}
inline Pose4 DecodePose(const RgbdImage& img) {
  return {img.depth[0] - kOffset, img.depth[1] - kOffset, img.depth[2] - kOffset,
          img.depth[3] - kOffset};
}
inline int DecodeObject(const RgbdImage& img) {
  return static_cast<int>(std::lround(img.depth[4])) - 1;
}

// The "camera" sees the object and the relative pose: the view encodes the pose of the
// end-effector relative to the object's placement (object frame = world shifted by offset).
class KinematicRobot : public Robot {
 public:
  Pose4 pose{0.3, 0.1, 0.3, 0.2};
  int object = 0;
  double execution_gain = 1.0;  // fraction of each commanded move actually executed
  bool fail_moves = false;
  double twist_sleep_s = 0.0;  // wall time each apply_twist takes
  // A simulated clock (as the simulator's): now() returns `clock`, which advances by dt per
  // twist plus clock_jump_s, and by move_time_s per move; otherwise now() is wall time.
  bool simulated_clock = false;
  double clock = 100.0;
  double clock_jump_s = 0.0;
  double move_time_s = 0.1;
  bool clock_throws = false;
  std::vector<Twist> twists;
  std::vector<double> gripper_commands;
  int stops = 0;
  int moves = 0;

  RgbdImage observe() override { return EncodeView(pose, object); }
  Pose4 ee_pose() override { return pose; }
  MoveResult move_to(const Pose4& target) override {
    if (fail_moves) return MoveResult::Fail("unreachable (test)");
    ++moves;
    clock += move_time_s;
    pose.x += execution_gain * (target.x - pose.x);
    pose.y += execution_gain * (target.y - pose.y);
    pose.z += execution_gain * (target.z - pose.z);
    pose.theta = WrapAngle(pose.theta + execution_gain * WrapAngle(target.theta - pose.theta));
    return MoveResult::Ok();
  }
  MoveResult apply_twist(const Twist& twist, double dt) override {
    if (twist_sleep_s > 0)
      std::this_thread::sleep_for(std::chrono::duration<double>(twist_sleep_s));
    twists.push_back(twist);
    clock += dt + clock_jump_s;
    pose = EndEffectorFromSE3(IntegrateTwist(EndEffectorToSE3(pose), twist, dt));
    return MoveResult::Ok();
  }
  void set_gripper(double command) override { gripper_commands.push_back(command); }
  // What gripper_state() reports (default: unknown); gripper_throws makes it throw.
  GripperState gripper;
  bool gripper_throws = false;
  GripperState gripper_state() override {
    if (gripper_throws) throw std::runtime_error("gripper state unavailable (test)");
    return gripper;
  }
  void stop() override { ++stops; }
  double now() override {
    if (clock_throws) throw std::runtime_error("clock unavailable (test)");
    return simulated_clock ? clock : Robot::now();
  }
};

// f(o_live, o_b) computed analytically from the poses encoded in the two views.
class AnalyticAligner : public AlignmentPredictor {
 public:
  double scale = 1.0;  // a mis-calibrated network: predicts scale * d
  bool emit_nan = false;
  // A yaw the image cannot show (a can turned about its axis): the predicted rotation is this
  // constant, whatever the pose.
  std::optional<double> unobservable_theta;
  Pose4 Predict(const RgbdImage& live, const RgbdImage& goal) override {
    if (emit_nan) return {std::nan(""), 0, 0, 0};
    Pose4 d = DisplacementInEndEffector(DecodePose(live), DecodePose(goal));
    return {scale * d.x, scale * d.y, scale * d.z, unobservable_theta.value_or(scale * d.theta)};
  }
  int ImageHeight() const override { return kSize; }
  int ImageWidth() const override { return kSize; }
  std::string Name() const override { return "analytic"; }
};

// BC-GUAPO's kind of aligner: not goal-conditioned, it predicts the displacement from the live
// view to one fixed bottleneck pose (the task's, learnt without a goal). It must be given an
// empty goal; goals_seen counts those that were not.
class NoGoalAligner : public AlignmentPredictor {
 public:
  explicit NoGoalAligner(const Pose4& target) : target(target) {}
  Pose4 target;
  int calls = 0, goals_seen = 0;
  Pose4 Predict(const RgbdImage& live, const RgbdImage& goal) override {
    ++calls;
    if (!goal.empty()) ++goals_seen;
    return DisplacementInEndEffector(DecodePose(live), target);
  }
  bool GoalConditioned() const override { return false; }
  int ImageHeight() const override { return kSize; }
  int ImageWidth() const override { return kSize; }
  std::string Name() const override { return "no-goal"; }
};

// One-hot of the object in view (K objects): retrieval finds the demo of the same object.
class OneHotEncoder : public Encoder {
 public:
  explicit OneHotEncoder(int k) : k_(k) {}
  int Dim() const override { return k_; }
  void Encode(const RgbdImage& image, std::span<float> out) override {
    for (auto& f : out) f = 0.01f;
    const int o = DecodeObject(image);
    if (o >= 0 && o < k_) out[static_cast<std::size_t>(o)] = 1.0f;
  }
  int ImageHeight() const override { return kSize; }
  int ImageWidth() const override { return kSize; }
  std::string EncoderName() const override { return "onehot"; }
  std::string WeightsHash() const override { return "0123456789abcdef"; }

 private:
  int k_;
};

// K demos, demo k of object k with bottleneck b_k and a short trajectory; 3 feature rows each.
inline Memory MakeMemory(int k, int steps = 5) {
  Memory m;
  m.source = "<test>";
  m.image_height = m.image_width = kSize;
  m.encoder_name = "onehot";
  m.weights_hash = "0123456789abcdef";
  RowMajorMatrixXf features(3 * k, k);
  std::vector<int> row_demo;
  for (int d = 0; d < k; ++d) {
    Demo demo;
    demo.name = "demo_0000" + std::to_string(d);
    demo.object_id = "object_" + std::to_string(d);
    demo.bottleneck_pose = {0.4 + 0.01 * d, -0.05, 0.2, -0.3};
    demo.bottleneck = EncodeView(demo.bottleneck_pose, d);
    demo.trajectory.dt = 0.05;
    for (int s = 0; s < steps; ++s) {
      Twist t;
      t.v = Vec3(0.0, 0.0, 0.02 * (s + 1) / steps);
      demo.trajectory.twist.push_back(t);
      demo.trajectory.gripper.push_back(s < steps / 2 ? 0.0 : 1.0);
    }
    m.demos.push_back(demo);
    for (int r = 0; r < 3; ++r) {
      features.row(3 * d + r).setConstant(0.01f);
      features(3 * d + r, d) = 1.0f + 0.1f * r;
      row_demo.push_back(d);
    }
  }
  m.index = std::make_unique<ExactCosineIndex>(std::move(features), std::move(row_demo));
  return m;
}

}  // namespace rarbot::runtime::testing
