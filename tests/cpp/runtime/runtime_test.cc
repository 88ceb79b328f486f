#include "rarbot/runtime/runtime.h"

#include <gtest/gtest.h>

#include <csignal>

#include "test_robot.h"

namespace rarbot::runtime {
namespace {

using testing::AnalyticAligner;
using testing::KinematicRobot;
using testing::MakeMemory;
using testing::OneHotEncoder;

std::unique_ptr<Runtime> Make(RuntimeConfig config = {},
                              std::shared_ptr<AnalyticAligner> aligner = nullptr) {
  if (!aligner) aligner = std::make_shared<AnalyticAligner>();
  return std::make_unique<Runtime>(std::make_shared<OneHotEncoder>(3), aligner, MakeMemory(3, 8),
                                   config);
}

TEST(Runtime, RetrieveAlignReplay) {
  auto rt = Make();
  KinematicRobot robot;
  robot.object = 1;
  const EpisodeRecord r = rt->RunEpisode(robot, 7);
  ASSERT_EQ(r.outcome, Outcome::kSuccess) << r.detail;
  EXPECT_EQ(r.episode, 7);
  EXPECT_EQ(r.demo, 1);
  EXPECT_EQ(r.demo_name, "demo_00001");
  EXPECT_EQ(r.demo_object, "object_1");
  EXPECT_TRUE(r.aligned);
  EXPECT_EQ(r.replay_steps, 8);
  EXPECT_EQ(robot.twists.size(), 8u);
  EXPECT_EQ(robot.stops, 0);
  EXPECT_FALSE(r.iterations.empty());
}

TEST(Runtime, RecordsThePhasesOnTheRobotClock) {
  auto rt = Make();
  KinematicRobot robot;
  robot.object = 1;
  robot.simulated_clock = true;
  const EpisodeRecord r = rt->RunEpisode(robot);
  ASSERT_EQ(r.outcome, Outcome::kSuccess) << r.detail;
  EXPECT_NEAR(r.align_robot_s, 0.1 * static_cast<double>(r.iterations.size()), 1e-9);
  EXPECT_NEAR(r.replay_robot_s, 8 * 0.05, 1e-9);  // 8 twists of dt 0.05 s
  EXPECT_LT(r.align_s, 5.0);                      // wall time, recorded separately
}

TEST(Runtime, AbnormalEndStopsTheRobot) {
  auto aligner = std::make_shared<AnalyticAligner>();
  aligner->emit_nan = true;
  auto rt = Make({}, aligner);
  KinematicRobot robot;
  const EpisodeRecord r = rt->RunEpisode(robot);
  EXPECT_EQ(r.outcome, Outcome::kNonFiniteOutput);
  EXPECT_EQ(robot.stops, 1);
  EXPECT_FALSE(r.aligned);
  EXPECT_EQ(r.replay_steps, 0);
}

TEST(Runtime, AlignOnlyConfig) {
  RuntimeConfig c;
  c.replay = false;
  auto rt = Make(c);
  KinematicRobot robot;
  const EpisodeRecord r = rt->RunEpisode(robot);
  EXPECT_EQ(r.outcome, Outcome::kSuccess);
  EXPECT_TRUE(robot.twists.empty());
}

TEST(Runtime, ThrowingStopDoesNotCrash) {
  auto aligner = std::make_shared<AnalyticAligner>();
  aligner->emit_nan = true;
  auto rt = Make({}, aligner);
  class BadStop : public KinematicRobot {
    void stop() override { throw std::runtime_error("driver bug"); }
  } robot;
  EXPECT_EQ(rt->RunEpisode(robot).outcome, Outcome::kNonFiniteOutput);
}

TEST(Runtime, DisagreementsAreAllNamed) {
  class OtherEncoder : public OneHotEncoder {
   public:
    OtherEncoder() : OneHotEncoder(3) {}
    std::string EncoderName() const override { return "clip"; }
    std::string WeightsHash() const override { return "ffff"; }
    int ImageHeight() const override { return 128; }
  };
  try {
    Runtime rt(std::make_shared<OtherEncoder>(), std::make_shared<AnalyticAligner>(), MakeMemory(3),
               {});
    FAIL();
  } catch (const std::invalid_argument& e) {
    const std::string what = e.what();
    EXPECT_NE(what.find("encoder image_size 128x8 != buffer image size 8x8"), std::string::npos)
        << what;
    EXPECT_NE(what.find("encoder name 'clip'"), std::string::npos) << what;
    EXPECT_NE(what.find("weights_hash 'ffff'"), std::string::npos) << what;
  }
}

double Distance(const Pose4& a, const Pose4& b) {
  return (a.Translation() - b.Translation()).norm();
}

TEST(Runtime, AnOracleGoalReplaysThatDemoAndIsRecorded) {
  auto rt = Make();
  KinematicRobot robot;
  robot.object = 0;  // retrieval would pick demo 0 (object_0)
  EpisodeRecord r = rt->RunEpisode(robot, 0, {"demo_00002"});
  ASSERT_EQ(r.outcome, Outcome::kSuccess) << r.detail;
  EXPECT_EQ(r.demo, 2);
  EXPECT_EQ(r.demo_name, "demo_00002");
  EXPECT_EQ(r.demo_object, "object_2");
  EXPECT_EQ(r.extra["goal"], "oracle");
  EXPECT_EQ(r.replay_steps, 8);
  for (const auto& it : r.iterations) EXPECT_EQ(it.demo, 2);
  r = rt->RunEpisode(robot, 1);
  EXPECT_EQ(r.demo, 0);
  EXPECT_EQ(r.extra["goal"], "retrieved");
}

TEST(Runtime, AnUnknownOracleGoalIsRefusedBeforeAnythingMoves) {
  auto rt = Make();
  KinematicRobot robot;
  try {
    rt->RunEpisode(robot, 0, {"demo_00009"});
    FAIL() << "a demo the memory does not have";
  } catch (const std::invalid_argument& e) {
    const std::string what = e.what();
    EXPECT_NE(what.find("demo 'demo_00009' is not in the memory of <test>"), std::string::npos)
        << what;
    EXPECT_NE(what.find("demo_00000 (object_0), demo_00001 (object_1), demo_00002 (object_2)"),
              std::string::npos)
        << what;
  }
  EXPECT_EQ(robot.moves, 0);
  EXPECT_TRUE(robot.twists.empty());
}

// An episode that ends after the aligner predicts no displacement: the policy's steps start
// from the pose the alignment reached.
class ScriptedPolicy : public Policy {
 public:
  Twist twist;
  std::vector<Pose4> seen;  // the pose each observation encodes
  int resets = 0;
  void Reset() override { ++resets; }
  PolicyAction Act(const RgbdImage& observation) override {
    seen.push_back(testing::DecodePose(observation));
    PolicyAction a;
    a.twist = twist;
    a.gripper = seen.size() > 2 ? 1.0 : 0.0;
    return a;
  }
  int ImageHeight() const override { return testing::kSize; }
  int ImageWidth() const override { return testing::kSize; }
  double Dt() const override { return 0.05; }
  std::string Name() const override { return "scripted"; }
  std::string Method() const override { return "bc"; }
};

std::unique_ptr<Runtime> NoGoalRuntime(const Pose4& target, RuntimeConfig config = {},
                                       bool with_encoder = false) {
  config.handle_sigint = false;
  auto aligner = std::make_shared<testing::NoGoalAligner>(target);
  if (with_encoder)
    return std::make_unique<Runtime>(std::make_shared<OneHotEncoder>(3), aligner, MakeMemory(3),
                                     config);
  Memory none;
  none.source = "<none>";
  return std::make_unique<Runtime>(nullptr, aligner, std::move(none), config);
}

TEST(Runtime, BcGuapoAlignsWithoutAGoalThenRunsThePolicyFromTheAlignedPose) {
  const Pose4 target{0.45, 0.02, 0.25, 0.1};
  for (const bool with_encoder : {false, true}) {
    SCOPED_TRACE(with_encoder ? "with an encoder" : "no encoder");
    auto rt = NoGoalRuntime(target, {}, with_encoder);
    auto policy = std::make_shared<ScriptedPolicy>();
    policy->twist.v = Vec3(0, 0, 0.02);
    PolicyRunConfig pc;
    pc.max_steps = 6;
    rt->SetInteractionPolicy(policy, pc);
    KinematicRobot robot;
    const EpisodeRecord r = rt->RunEpisode(robot, 4);
    ASSERT_EQ(r.outcome, Outcome::kSuccess) << r.detail;
    EXPECT_EQ(r.method, "bc-guapo");
    EXPECT_TRUE(r.aligned);
    EXPECT_EQ(r.demo, -1);
    EXPECT_EQ(r.extra["goal"], "none");
    EXPECT_GT(robot.moves, 0);
    ASSERT_EQ(r.policy_steps.size(), 6u);
    EXPECT_EQ(r.replay_steps, 6);
    EXPECT_EQ(robot.twists.size(), 6u);
    EXPECT_EQ(robot.gripper_commands, (std::vector<double>{0.0, 1.0}));
    ASSERT_EQ(policy->seen.size(), 6u);
    EXPECT_LT(Distance(policy->seen[0], target), 5e-3);  // the policy starts where alignment ended
    // z_E points down; the views encode the pose in float32 depth
    EXPECT_NEAR(policy->seen[0].z - robot.pose.z, 6 * 0.05 * 0.02, 1e-5);
    EXPECT_EQ(policy->resets, 1);
    EXPECT_EQ(robot.stops, 0);
  }
}

TEST(Runtime, BcGuapoPolicyStepsAreCheckedLikeThePolicyRunnersAndStopTheArm) {
  auto rt = NoGoalRuntime({0.45, 0.02, 0.25, 0.1});
  auto policy = std::make_shared<ScriptedPolicy>();
  policy->twist.v = Vec3(0, 0, 5.0);  // far above the speed limit
  rt->SetInteractionPolicy(policy);
  KinematicRobot robot;
  const EpisodeRecord r = rt->RunEpisode(robot);
  EXPECT_TRUE(r.aligned);
  EXPECT_EQ(r.outcome, Outcome::kSpeedLimit) << r.detail;
  EXPECT_NE(r.detail.find("(policy step 0)"), std::string::npos) << r.detail;
  EXPECT_EQ(r.policy_steps.size(), 1u);
  EXPECT_TRUE(robot.twists.empty());
  EXPECT_EQ(robot.stops, 1);
  // Back to replay: a non-goal aligner has nothing to replay, refused before moving.
  rt->SetInteractionPolicy(nullptr);
  KinematicRobot still;
  EXPECT_THROW(rt->RunEpisode(still), std::invalid_argument);
  EXPECT_EQ(still.moves, 0);
  PolicyRunConfig bad;
  bad.max_steps = 0;
  EXPECT_THROW(rt->SetInteractionPolicy(policy, bad), std::invalid_argument);
}

TEST(Runtime, ANonGoalAlignerWithoutAPolicyAlignsOnlyOrToAnOracleDemo) {
  const Pose4 target{0.45, 0.02, 0.25, 0.1};
  RuntimeConfig align_only;
  align_only.replay = false;
  auto rt = NoGoalRuntime(target, align_only);
  KinematicRobot robot;
  EpisodeRecord r = rt->RunEpisode(robot);
  ASSERT_EQ(r.outcome, Outcome::kSuccess) << r.detail;
  EXPECT_EQ(r.method, "rar");
  EXPECT_EQ(r.extra["goal"], "none");
  EXPECT_LT(Distance(robot.pose, target), 5e-3);
  // With a memory: the oracle demo's trajectory is replayed after the goal-less alignment.
  auto with_memory = NoGoalRuntime(target, {}, true);
  KinematicRobot other;
  r = with_memory->RunEpisode(other, 0, {"demo_00001"});
  ASSERT_EQ(r.outcome, Outcome::kSuccess) << r.detail;
  EXPECT_EQ(r.demo, 1);
  EXPECT_EQ(r.replay_steps, 5);
  EXPECT_EQ(r.extra["goal"], "oracle");
}

TEST(Runtime, ComponentsANonGoalAlignerRefuses) {
  // A goal-conditioned aligner needs the encoder.
  EXPECT_THROW(Runtime(nullptr, std::make_shared<AnalyticAligner>(), Memory{}, {}),
               std::invalid_argument);
  RuntimeConfig refine;
  refine.align.refine.enabled = true;
  EXPECT_THROW(NoGoalRuntime({0.45, 0, 0.25, 0}, refine), std::invalid_argument);
  auto rt = NoGoalRuntime({0.45, 0, 0.25, 0});
  EXPECT_THROW(rt->SetAlignConfig(refine.align), std::invalid_argument);
  EXPECT_FALSE(rt->config().align.refine.enabled);  // the refused config is not kept
  RuntimeConfig negative;
  negative.demos_per_object = -1;
  try {
    Make(negative);
    FAIL() << "demos_per_object -1";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("RuntimeConfig.demos_per_object = -1"), std::string::npos)
        << e.what();
  }
}

}  // namespace
}  // namespace rarbot::runtime

namespace rarbot::runtime {
namespace {

// A real SIGINT in the middle of an episode (raised from inside a motion command): the loop
// sees the flag at its next check, the episode ends "interrupted" and the robot is stopped.
TEST(Runtime, SigintDuringAnEpisodeStopsTheRobot) {
  class CtrlC : public testing::KinematicRobot {
   public:
    MoveResult move_to(const Pose4& target) override {
      if (++calls == 2) std::raise(SIGINT);
      return KinematicRobot::move_to(target);
    }
    int calls = 0;
  } robot;
  ClearInterrupt();
  auto rt = Make();
  const EpisodeRecord r = rt->RunEpisode(robot);
  EXPECT_EQ(r.outcome, Outcome::kInterrupted) << r.detail;
  EXPECT_EQ(robot.stops, 1);
  EXPECT_EQ(robot.calls, 2);
  ClearInterrupt();
}

}  // namespace
}  // namespace rarbot::runtime
