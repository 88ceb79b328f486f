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
