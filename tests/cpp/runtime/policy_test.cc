// Closed-loop policies (the baselines): VINN's softmax(-distance) average of the k nearest
// frames' actions, the runner's safety checks and records, and the frame memory loaded from a
// real buffer.
#include "rarbot/runtime/policy.h"

#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>

#include "rarbot/buffer.h"
#include "rarbot/runtime/judged_episode.h"
#include "test_robot.h"
#include "test_support.h"

#if defined(RARBOT_HAS_sim)
#include "rarbot/sim/catalog.h"
#include "rarbot/sim/collection.h"
#include "rarbot/sim/sim_robot.h"
#endif

namespace rarbot::runtime {
namespace {

using testing::KinematicRobot;
using testing::kSize;

// An encoder whose feature is set by the test (the query VINN searches with).
class FixedEncoder : public Encoder {
 public:
  std::vector<float> feature{1.0f, 0.0f};
  int Dim() const override { return static_cast<int>(feature.size()); }
  void Encode(const RgbdImage&, std::span<float> out) override {
    std::copy(feature.begin(), feature.end(), out.begin());
  }
  int ImageHeight() const override { return kSize; }
  int ImageWidth() const override { return kSize; }
  std::string EncoderName() const override { return "fixed"; }
  std::string WeightsHash() const override { return "0123456789abcdef"; }
};

// Two demos of 3 steps; frame (d, s) has feature at angle a_ds in the plane, and step s of demo
// d commands v_z = 0.01 * (10 d + s + 1), gripper d.
FrameMemory TwoDemoFrames(const std::vector<double>& angles) {
  FrameMemory m;
  m.source = "<test>";
  m.image_height = m.image_width = kSize;
  m.encoder_name = "fixed";
  m.weights_hash = "0123456789abcdef";
  RowMajorMatrixXf f(6, 2);
  std::vector<int> row_demo;
  for (int d = 0; d < 2; ++d) {
    Demo demo;
    demo.name = "demo_0000" + std::to_string(d);
    demo.trajectory.dt = 0.05;
    for (int s = 0; s < 3; ++s) {
      Twist t;
      t.v = Vec3(0, 0, 0.01 * (10 * d + s + 1));
      demo.trajectory.twist.push_back(t);
      demo.trajectory.gripper.push_back(d);
      const int r = 3 * d + s;
      f(r, 0) = static_cast<float>(std::cos(angles[static_cast<std::size_t>(r)]));
      f(r, 1) = static_cast<float>(std::sin(angles[static_cast<std::size_t>(r)]));
      row_demo.push_back(d);
      m.row_step.push_back(s);
    }
    m.demos.push_back(demo);
  }
  m.index = std::make_unique<ExactCosineIndex>(std::move(f), std::move(row_demo));
  return m;
}

TEST(VinnPolicy, AveragesTheNearestFramesActionsWithSoftmaxOfMinusDistance) {
  auto enc = std::make_shared<FixedEncoder>();  // query at angle 0
  const std::vector<double> angles{0.9, 0.1, 1.2, 0.3, 1.5, 2.0};
  // k = 1: the nearest frame's action exactly (demo 0, step 1).
  VinnPolicy one(enc, TwoDemoFrames(angles), VinnConfig{1, 1.0});
  PolicyAction a = one.Act(RgbdImage(kSize, kSize));
  EXPECT_EQ(a.demo, 0);
  EXPECT_EQ(a.step, 1);
  EXPECT_NEAR(a.twist.v.z(), 0.02, 1e-12);
  EXPECT_DOUBLE_EQ(a.gripper, 0.0);
  EXPECT_NEAR(a.similarity, std::cos(0.1), 1e-6);
  // k = 2: frames (0, 1) at 0.1 rad and (1, 0) at 0.3 rad; distance = 2 sin(angle / 2).
  for (double temperature : {1.0, 0.05}) {
    VinnPolicy two(enc, TwoDemoFrames(angles), VinnConfig{2, temperature});
    a = two.Act(RgbdImage(kSize, kSize));
    const double d0 = 2 * std::sin(0.05), d1 = 2 * std::sin(0.15);
    const double w0 = std::exp(-d0 / temperature), w1 = std::exp(-d1 / temperature);
    const double p0 = w0 / (w0 + w1), p1 = w1 / (w0 + w1);
    EXPECT_NEAR(a.twist.v.z(), p0 * 0.02 + p1 * 0.11, 1e-6) << temperature;
    EXPECT_NEAR(a.gripper, p1, 1e-6) << temperature;
  }
  EXPECT_NE(one.Name().find("k=1"), std::string::npos) << one.Name();
  EXPECT_EQ(one.Method(), "vinn");
  EXPECT_DOUBLE_EQ(one.Dt(), 0.05);
}

TEST(VinnPolicy, RefusesComponentsThatDisagree) {
  const std::vector<double> angles(6, 0.0);
  EXPECT_THROW(VinnPolicy(std::make_shared<FixedEncoder>(), TwoDemoFrames(angles), {0, 1.0}),
               std::invalid_argument);  // k < 1
  auto wide = std::make_shared<FixedEncoder>();
  wide->feature = {1, 0, 0};
  try {
    VinnPolicy(wide, TwoDemoFrames(angles), {});
    FAIL() << "a 3-dim encoder over 2-dim frame features";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("encoder dim 3 != buffer frame features dim 2"),
              std::string::npos)
        << e.what();
  }
  FrameMemory other = TwoDemoFrames(angles);
  other.encoder_name = "dino";
  EXPECT_THROW(VinnPolicy(std::make_shared<FixedEncoder>(), std::move(other), {}),
               std::invalid_argument);
  FrameMemory mixed = TwoDemoFrames(angles);
  mixed.demos[1].trajectory.dt = 0.1;
  try {
    VinnPolicy(std::make_shared<FixedEncoder>(), std::move(mixed), {});
    FAIL() << "demos of different dt";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("demo_00001: trajectory dt 0.1"), std::string::npos)
        << e.what();
  }
}

// A policy that commands a fixed action (or a sequence), counting its resets.
class ScriptedPolicy : public Policy {
 public:
  std::vector<PolicyAction> actions;  // step i commands actions[min(i, size - 1)]
  int resets = 0, calls = 0;
  void Reset() override {
    ++resets;
    calls = 0;
  }
  PolicyAction Act(const RgbdImage& observation) override {
    EXPECT_EQ(observation.height, kSize);
    const auto i = std::min<std::size_t>(static_cast<std::size_t>(calls++), actions.size() - 1);
    return actions[i];
  }
  int ImageHeight() const override { return kSize; }
  int ImageWidth() const override { return kSize; }
  double Dt() const override { return 0.05; }
  std::string Name() const override { return "scripted"; }
  std::string Method() const override { return "scripted"; }
};

// v_z > 0 moves down: z_E points down (geometry.h, gripper-down).
PolicyAction Down(double vz, double gripper = 0.0) {
  PolicyAction a;
  a.twist.v = Vec3(0, 0, vz);
  a.gripper = gripper;
  return a;
}

PolicyRunConfig Quick(int steps) {
  PolicyRunConfig c;
  c.max_steps = steps;
  c.handle_sigint = false;
  return c;
}

TEST(PolicyRunner, RunsMaxStepsClosedLoopAndRecordsEachStep) {
  auto policy = std::make_shared<ScriptedPolicy>();
  policy->actions = {Down(0.02), Down(0.04, 1.0)};
  PolicyRunner runner(policy, Quick(7), SafetyLimits{});
  KinematicRobot robot;
  robot.simulated_clock = true;
  const double z0 = robot.pose.z;
  const EpisodeRecord r = runner.RunEpisode(robot, 3);
  EXPECT_EQ(r.outcome, Outcome::kSuccess) << r.detail;
  EXPECT_EQ(r.method, "scripted");
  EXPECT_EQ(r.episode, 3);
  EXPECT_EQ(r.replay_steps, 7);
  ASSERT_EQ(r.policy_steps.size(), 7u);
  EXPECT_EQ(robot.twists.size(), 7u);
  EXPECT_EQ(robot.gripper_commands, (std::vector<double>{0.0, 1.0}));  // sent when it changes
  EXPECT_NEAR(z0 - robot.pose.z, 0.05 * (0.02 + 6 * 0.04), 1e-9);
  EXPECT_NEAR(r.replay_robot_s, 7 * 0.05, 1e-9);
  EXPECT_EQ(r.policy_steps[1].step, 1);
  EXPECT_DOUBLE_EQ(r.policy_steps[1].twist.v.z(), 0.04);
  EXPECT_EQ(robot.stops, 0);
  runner.RunEpisode(robot, 4);
  EXPECT_EQ(policy->resets, 2);  // each episode starts afresh
  // The record survives its JSON line.
  const EpisodeRecord back = EpisodeRecordFromJson(ToJson(r));
  EXPECT_EQ(back.method, "scripted");
  ASSERT_EQ(back.policy_steps.size(), 7u);
  EXPECT_DOUBLE_EQ(back.policy_steps[6].twist.v.z(), 0.04);
  EXPECT_DOUBLE_EQ(back.policy_steps[6].gripper, 1.0);
  // A record of the method written before policies existed reads as the method's.
  nlohmann::json old = ToJson(EpisodeRecord{});
  old.erase("method");
  old.erase("policy_steps");
  EXPECT_EQ(EpisodeRecordFromJson(old).method, "rar");
}

TEST(PolicyRunner, SafetyViolationsEndTheEpisodeAndStopTheArm) {
  struct Case {
    PolicyAction first, action;
    Outcome outcome;
    const char* detail;
  };
  SafetyLimits limits;
  limits.workspace_min = Vec3(-1, -1, 0.29);
  limits.workspace_max = Vec3(1, 1, 1.0);
  PolicyAction nan = Down(0.0);
  nan.twist.w.x() = std::nan("");
  const PolicyAction slow = Down(0.01);
  for (const Case& c :
       {Case{slow, Down(0.6), Outcome::kSpeedLimit, "max_linear_speed"},  // limit 0.5 m/s
        Case{Down(0.1), Down(-0.45), Outcome::kAccelerationLimit, "max_linear_accel"},  // 11 m/s^2
        Case{slow, Down(0.2), Outcome::kWorkspaceViolation, "policy target"},  // z 0.2895 < 0.29
        Case{slow, nan, Outcome::kNonFiniteOutput, "policy twist"},
        Case{slow, Down(0.0, 1.5), Outcome::kNonFiniteOutput, "gripper command 1.5"}}) {
    auto policy = std::make_shared<ScriptedPolicy>();
    policy->actions = {c.first, c.action};
    PolicyRunner runner(policy, Quick(10), limits);
    KinematicRobot robot;  // z = 0.3
    const EpisodeRecord r = runner.RunEpisode(robot);
    EXPECT_EQ(r.outcome, c.outcome) << r.detail;
    EXPECT_NE(r.detail.find("(policy step 1)"), std::string::npos) << r.detail;
    EXPECT_NE(r.detail.find(c.detail), std::string::npos) << r.detail;
    EXPECT_EQ(r.replay_steps, 1);
    EXPECT_GE(robot.stops, 1);
  }
  PolicyRunConfig bad = Quick(0);
  EXPECT_THROW(PolicyRunner(std::make_shared<ScriptedPolicy>(), bad, limits),
               std::invalid_argument);
}

TEST(PolicyRunner, JudgedLikeTheMethod) {
  auto policy = std::make_shared<ScriptedPolicy>();
  policy->actions = {Down(0.01)};
  PolicyRunner runner(policy, Quick(2), SafetyLimits{});
  KinematicRobot robot;  // no episode control: the runtime's outcome is the verdict
  const EpisodeRecord r =
      RunJudgedEpisode([&](Robot& rb, int e) { return runner.RunEpisode(rb, e); }, robot, 5, 42);
  EXPECT_EQ(r.seed, 42u);
  EXPECT_EQ(r.episode, 5);
  EXPECT_TRUE(EpisodeSucceeded(r));
}

// The frame memory from a real buffer: rows of the buffer's frame features, their steps and the
// trajectories' actions; a buffer without frame features is refused naming what to run.
TEST(FrameMemory, LoadsTheBuffersFrameFeatures) {
  rarbot::testing::TempDir dir;
  MemoryBuffer buffer = MemoryBuffer::Create(dir.path());
  FrameFeatureSet fs;
  for (int d = 0; d < 2; ++d) {
    Demonstration demo;
    demo.object_id = "thing_" + std::to_string(d);
    demo.object_class = "thing";
    demo.task = "grasp";
    demo.split = "train";
    demo.bottleneck = RgbdImage(kSize, kSize);
    demo.obs_rgb.assign(kSize * kSize * 3, 0);
    demo.obs_depth.assign(kSize * kSize, 0.5f);
    demo.obs_pose = {Pose4{}};
    demo.obs_label = {Pose4{}};
    for (int s = 0; s < 3 + d; ++s) {
      Twist t;
      t.v = Vec3(0, 0, 0.01 * (s + 1));
      demo.traj_twist.push_back(t);
      demo.traj_gripper.push_back(0.0);
    }
    demo.traj_rgb.assign(demo.traj_twist.size() * kSize * kSize * 3, 0);
    demo.traj_depth.assign(demo.traj_twist.size() * kSize * kSize, 0.5f);
    const std::string name = buffer.Append(demo);
    std::vector<float> rows;
    for (std::size_t s = 0; s < demo.traj_twist.size(); ++s)
      rows.insert(rows.end(), {1.0f, static_cast<float>(s + 3 * d)});
    fs.Add(name, rows, 2);
  }
  EXPECT_THROW(LoadFrameMemory(dir.path(), "fixed", "0123456789abcdef"), std::invalid_argument);
  buffer.WriteFrameFeatures("fixed", "0123456789abcdef", fs);
  FrameMemory m = LoadFrameMemory(dir.path(), "fixed", "0123456789abcdef");
  EXPECT_EQ(m.index->Size(), 7);
  EXPECT_EQ(m.row_step, (std::vector<int>{0, 1, 2, 0, 1, 2, 3}));
  ASSERT_EQ(m.demos.size(), 2u);
  EXPECT_EQ(m.demos[1].trajectory.twist.size(), 4u);
  auto enc = std::make_shared<FixedEncoder>();
  enc->feature = {1.0f, 4.0f};  // nearest: demo 1 step 1 (1, 4)
  VinnPolicy vinn(enc, std::move(m), VinnConfig{1, 1.0});
  const PolicyAction a = vinn.Act(RgbdImage(kSize, kSize));
  EXPECT_EQ(a.demo, 1);
  EXPECT_EQ(a.step, 1);
  EXPECT_NEAR(a.twist.v.z(), 0.02, 1e-12);
  try {
    LoadFrameMemory(dir.path(), "clip", "0123456789abcdef");
    FAIL();
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("extract-features"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("fixed@0123456789ab"), std::string::npos) << e.what();
  }
}

// The approach's frame features become rows whose actions are the approach's twists (steps
// -A .. -1 relative to b^W), and demos_per_object keeps the first N demos of each object.
TEST(FrameMemory, HoldsTheApproachAndTheFirstDemosOfEachObject) {
  rarbot::testing::TempDir dir;
  MemoryBuffer buffer = MemoryBuffer::Create(dir.path());
  FrameFeatureSet fs;
  const char* objects[] = {"thing_0", "thing_0", "thing_1"};
  for (int d = 0; d < 3; ++d) {
    Demonstration demo;
    demo.object_id = objects[d];
    demo.object_class = "thing";
    demo.task = "grasp";
    demo.split = "train";
    demo.bottleneck = RgbdImage(kSize, kSize);
    demo.obs_rgb.assign(kSize * kSize * 3, 0);
    demo.obs_depth.assign(kSize * kSize, 0.5f);
    demo.obs_pose = {Pose4{}};
    demo.obs_label = {Pose4{}};
    for (int s = 0; s < 3; ++s) {
      Twist t;
      t.v = Vec3(0, 0, 0.01 * (s + 1));
      demo.traj_twist.push_back(t);
      demo.traj_gripper.push_back(1.0);
    }
    demo.traj_rgb.assign(3 * kSize * kSize * 3, 0);
    demo.traj_depth.assign(3 * kSize * kSize, 0.5f);
    std::vector<float> approach;
    if (d == 0) {  // two approach steps, down at 0.1 m/s and 0.2 m/s, gripper open
      for (int s = 0; s < 2; ++s) {
        Twist t;
        t.v = Vec3(0, 0, -0.1 * (s + 1));
        demo.approach_twist.push_back(t);
        demo.approach_gripper.push_back(0.0);
        approach.push_back(0.0f);
        approach.push_back(1.0f + static_cast<float>(s));
      }
      demo.approach_rgb.assign(2 * kSize * kSize * 3, 0);
      demo.approach_depth.assign(2 * kSize * kSize, 0.5f);
    }
    const std::string name = buffer.Append(demo);
    std::vector<float> rows;
    for (int s = 0; s < 3; ++s) {
      rows.push_back(1.0f);
      rows.push_back(static_cast<float>(s + 3 * d));
    }
    fs.Add(name, rows, 2, approach);
  }
  buffer.WriteFrameFeatures("fixed", "0123456789abcdef", fs);
  FrameMemory all = LoadFrameMemory(dir.path(), "fixed", "0123456789abcdef", {}, 0);
  EXPECT_EQ(all.demos.size(), 3u);
  EXPECT_EQ(all.index->Size(), 11);
  FrameMemory m = LoadFrameMemory(dir.path(), "fixed", "0123456789abcdef", {}, 1);
  ASSERT_EQ(m.demos.size(), 2u);  // the second thing_0 is left out
  EXPECT_EQ(m.demos[1].object_id, "thing_1");
  EXPECT_EQ(m.index->Size(), 8);
  EXPECT_EQ(m.row_step, (std::vector<int>{-2, -1, 0, 1, 2, 0, 1, 2}));
  ASSERT_EQ(m.row_twist.size(), 8u);
  EXPECT_DOUBLE_EQ(m.row_twist[1].v.z(), -0.2);
  EXPECT_EQ(m.row_gripper, (std::vector<double>{0, 0, 1, 1, 1, 1, 1, 1}));
  auto enc = std::make_shared<FixedEncoder>();
  enc->feature = {0.0f, 1.0f};  // nearest: the first approach row (0, 1)
  VinnPolicy vinn(enc, std::move(m), VinnConfig{1, 1.0});
  const PolicyAction a = vinn.Act(RgbdImage(kSize, kSize));
  EXPECT_EQ(a.demo, 0);
  EXPECT_EQ(a.step, -2);
  EXPECT_NEAR(a.twist.v.z(), -0.1, 1e-12);
  EXPECT_EQ(a.gripper, 0.0);
  EXPECT_THROW(LoadFrameMemory(dir.path(), "fixed", "0123456789abcdef", {}, -1),
               std::invalid_argument);
}

#if defined(RARBOT_HAS_sim)
// The wrist depth mean-pooled to 16 x 16: near views of the same scene are near features.
class PooledDepthEncoder : public Encoder {
 public:
  int Dim() const override { return 256; }
  void Encode(const RgbdImage& image, std::span<float> out) override {
    std::fill(out.begin(), out.end(), 0.0f);
    for (int y = 0; y < image.height; ++y)
      for (int x = 0; x < image.width; ++x)
        out[static_cast<std::size_t>((y * 16 / image.height) * 16 + x * 16 / image.width)] +=
            image.depth[static_cast<std::size_t>(y * image.width + x)];
  }
  int ImageHeight() const override { return 128; }
  int ImageWidth() const override { return 128; }
  std::string EncoderName() const override { return "pooled_depth"; }
  std::string WeightsHash() const override { return "0123456789abcdef"; }
};

// End to end in the simulator: the collection's recorded frames as VINN's memory; from b^W of
// the demonstration's placement the live view is the first frames', so VINN (k = 1) commands the
// demonstration's first segment (the approach above the can), through the runner's checks.
TEST(VinnPolicy, InTheSimulatorFollowsTheDemonstrationFromTheBottleneck) {
  const sim::Catalog catalog = sim::Catalog::Procedural(0);
  sim::CollectionConfig cfg;
  cfg.observations = 2;
  cfg.seed = 3;
  cfg.demo_settle = 0.1;
  const sim::CollectionResult collected = sim::CollectObject(catalog.Get("can_train_0"), cfg);
  const Demonstration& d = collected.demo;
  ASSERT_TRUE(d.has_frames());
  auto encoder = std::make_shared<PooledDepthEncoder>();
  FrameMemory m;
  m.source = "<collected>";
  m.image_height = d.height();
  m.image_width = d.width();
  m.encoder_name = encoder->EncoderName();
  m.weights_hash = encoder->WeightsHash();
  Demo demo;
  demo.name = "demo_00000";
  demo.object_id = d.object_id;
  demo.trajectory = {d.dt, d.traj_twist, d.traj_gripper};
  m.demos.push_back(demo);
  const std::size_t px = static_cast<std::size_t>(d.height()) * d.width();
  RowMajorMatrixXf features(static_cast<Eigen::Index>(d.num_steps()), encoder->Dim());
  for (std::size_t t = 0; t < d.num_steps(); ++t) {
    RgbdImage frame(d.height(), d.width());
    std::copy_n(d.traj_depth.begin() + static_cast<long>(t * px), px, frame.depth.begin());
    std::vector<float> f(static_cast<std::size_t>(encoder->Dim()));
    encoder->Encode(frame, f);
    features.row(static_cast<Eigen::Index>(t)) =
        Eigen::Map<const Eigen::RowVectorXf>(f.data(), encoder->Dim());
    m.row_step.push_back(static_cast<int>(t));
  }
  m.index =
      std::make_unique<ExactCosineIndex>(std::move(features), std::vector<int>(d.num_steps(), 0));
  auto vinn = std::make_shared<VinnPolicy>(encoder, std::move(m), VinnConfig{1, 1.0});

  auto world = std::make_shared<sim::World>(catalog.Get("can_train_0"));
  sim::SimRobot robot(world);
  robot.ResetEpisode(cfg.seed);  // the demonstration's placement
  ASSERT_TRUE(robot.move_to(d.bottleneck_pose).ok);
  // The first segment: the approach from b^W to above the grasp, 1.2 s = 24 steps.
  const int steps = 10;
  PolicyRunner runner(vinn, Quick(steps), LimitsForRobot(SafetyLimits{}, robot.info()));
  const EpisodeRecord r = runner.RunEpisode(robot);
  ASSERT_EQ(r.outcome, Outcome::kSuccess) << r.detail;
  ASSERT_EQ(r.policy_steps.size(), static_cast<std::size_t>(steps));
  EXPECT_EQ(r.method, "vinn");
  EXPECT_EQ(r.demo_object, "can_train_0");
  for (const PolicyStepRecord& st : r.policy_steps) {
    EXPECT_LT(st.demo_step, 24) << "step " << st.step;
    EXPECT_LT((st.twist.ToVector() - d.traj_twist[0].ToVector()).norm(), 1e-9) << st.step;
    EXPECT_DOUBLE_EQ(st.gripper, d.traj_gripper[0]);
  }
}

// With the approach in its memory, VINN from the scene's start pose (where the protocol's
// episodes begin) recognises the approach's first frames and commands the approach's twists.
TEST(VinnPolicy, InTheSimulatorFollowsTheApproachFromTheStartPose) {
  const sim::Catalog catalog = sim::Catalog::Procedural(0);
  sim::CollectionConfig cfg;
  cfg.observations = 2;
  cfg.seed = 3;
  cfg.demo_settle = 0.1;
  const Demonstration d = sim::CollectObject(catalog.Get("can_train_0"), cfg).demo;
  ASSERT_TRUE(d.has_approach());
  auto encoder = std::make_shared<PooledDepthEncoder>();
  FrameMemory m;
  m.source = "<collected>";
  m.image_height = d.height();
  m.image_width = d.width();
  m.encoder_name = encoder->EncoderName();
  m.weights_hash = encoder->WeightsHash();
  Demo demo;
  demo.name = "demo_00000";
  demo.object_id = d.object_id;
  demo.trajectory = {d.dt, d.traj_twist, d.traj_gripper};
  m.demos.push_back(demo);
  const std::size_t px = static_cast<std::size_t>(d.height()) * d.width();
  const std::size_t a = d.num_approach_steps(), n = a + d.num_steps();
  RowMajorMatrixXf features(static_cast<Eigen::Index>(n), encoder->Dim());
  for (std::size_t r = 0; r < n; ++r) {
    const bool approach = r < a;
    const std::size_t t = approach ? r : r - a;
    RgbdImage frame(d.height(), d.width());
    std::copy_n((approach ? d.approach_depth : d.traj_depth).begin() + static_cast<long>(t * px),
                px, frame.depth.begin());
    std::vector<float> f(static_cast<std::size_t>(encoder->Dim()));
    encoder->Encode(frame, f);
    features.row(static_cast<Eigen::Index>(r)) =
        Eigen::Map<const Eigen::RowVectorXf>(f.data(), encoder->Dim());
    m.row_step.push_back(approach ? static_cast<int>(r) - static_cast<int>(a)
                                  : static_cast<int>(t));
    m.row_twist.push_back(approach ? d.approach_twist[t] : d.traj_twist[t]);
    m.row_gripper.push_back(approach ? d.approach_gripper[t] : d.traj_gripper[t]);
  }
  m.index = std::make_unique<ExactCosineIndex>(std::move(features), std::vector<int>(n, 0));
  auto vinn = std::make_shared<VinnPolicy>(encoder, std::move(m), VinnConfig{1, 1.0});

  auto world = std::make_shared<sim::World>(catalog.Get("can_train_0"));
  sim::SimRobot robot(world);
  robot.ResetEpisode(cfg.seed);  // the start pose, above the table centre
  const int steps = 10;
  PolicyRunner runner(vinn, Quick(steps), LimitsForRobot(SafetyLimits{}, robot.info()));
  const EpisodeRecord r = runner.RunEpisode(robot);
  ASSERT_EQ(r.outcome, Outcome::kSuccess) << r.detail;
  ASSERT_EQ(r.policy_steps.size(), static_cast<std::size_t>(steps));
  // One of the first frames (the approach starts from rest: its first views barely differ).
  EXPECT_LE(r.policy_steps.front().demo_step, -static_cast<int>(a) + 5);
  for (const PolicyStepRecord& st : r.policy_steps) {
    ASSERT_LT(st.demo_step, 0) << "step " << st.step << ": not an approach frame";
    const auto k = static_cast<std::size_t>(st.demo_step + static_cast<int>(a));
    EXPECT_LT((st.twist.ToVector() - d.approach_twist[k].ToVector()).norm(), 1e-9) << st.step;
  }
}
#endif

}  // namespace
}  // namespace rarbot::runtime
