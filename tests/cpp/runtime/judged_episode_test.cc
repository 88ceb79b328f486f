// RunJudgedEpisode on a robot with episode control: reset from the seed, the after_reset hook
// between the reset and the first command, the simulator's verdict in the record, and a reset or
// verdict that throws ending the episode robot_failure with the arm stopped.
#include "rarbot/runtime/judged_episode.h"

#include <gtest/gtest.h>

#include <stdexcept>
#include <string>
#include <vector>

#include "test_robot.h"

namespace rarbot::runtime {
namespace {

using testing::AnalyticAligner;
using testing::KinematicRobot;
using testing::MakeMemory;
using testing::OneHotEncoder;

// A kinematic arm with episode control; `log` says in which order things happened.
class JudgedRobot : public KinematicRobot, public EpisodeControl {
 public:
  std::vector<std::string> log;
  bool throw_on_reset = false, throw_on_judge = false;
  EpisodeControl* episode_control() override { return this; }
  RgbdImage observe() override {
    log.push_back("observe");
    return KinematicRobot::observe();
  }
  void ResetEpisode(std::uint64_t seed) override {
    if (throw_on_reset) throw std::runtime_error("simulator gone");
    log.push_back("reset " + std::to_string(seed));
  }
  TaskOutcome JudgeEpisode(bool settle, double settle_s) override {
    if (throw_on_judge) throw std::runtime_error("verdict lost");
    log.push_back("judge " + std::to_string(settle) + " " + std::to_string(settle_s));
    return {true, 1.0, "lift 0.12 m", "mug_test", "intra", "grasp"};
  }
};

std::unique_ptr<Runtime> Make() {
  return std::make_unique<Runtime>(std::make_shared<OneHotEncoder>(3),
                                   std::make_shared<AnalyticAligner>(), MakeMemory(3, 8),
                                   RuntimeConfig{});
}

TEST(JudgedEpisode, ResetsRunsTheHookThenJudges) {
  auto rt = Make();
  JudgedRobot robot;
  robot.object = 1;
  JudgedEpisodeOptions options;
  options.settle_s = 1.5;
  options.after_reset = [&robot] { robot.log.push_back("after_reset"); };
  const EpisodeRecord r = RunJudgedEpisode(*rt, robot, 4, 99, options);
  ASSERT_EQ(r.outcome, Outcome::kSuccess) << r.detail;
  ASSERT_GE(robot.log.size(), 4u);
  EXPECT_EQ(robot.log[0], "reset 99");
  EXPECT_EQ(robot.log[1], "after_reset");
  EXPECT_EQ(robot.log[2], "observe");
  EXPECT_EQ(robot.log.back(), "judge 1 1.500000");  // a completed episode settles first
  EXPECT_EQ(r.seed, 99u);
  EXPECT_EQ(r.object, "mug_test");
  EXPECT_TRUE(EpisodeSucceeded(r));
  EXPECT_EQ(r.extra["task_detail"], "lift 0.12 m");
  EXPECT_EQ(r.extra["split"], "intra");
}

TEST(JudgedEpisode, FailedResetOrVerdictIsARobotFailureAndStopsTheArm) {
  auto rt = Make();
  JudgedRobot robot;
  robot.throw_on_reset = true;
  bool hook = false;
  JudgedEpisodeOptions options;
  options.after_reset = [&hook] { hook = true; };
  EpisodeRecord r = RunJudgedEpisode(*rt, robot, 0, 5, options);
  EXPECT_EQ(r.outcome, Outcome::kRobotFailure);
  EXPECT_NE(r.detail.find("episode reset failed: simulator gone"), std::string::npos) << r.detail;
  EXPECT_FALSE(hook);
  EXPECT_TRUE(robot.twists.empty());
  EXPECT_EQ(robot.stops, 1);
  JudgedRobot lost;
  lost.object = 1;
  lost.throw_on_judge = true;
  r = RunJudgedEpisode(*rt, lost, 0, 5);
  EXPECT_EQ(r.outcome, Outcome::kRobotFailure);
  EXPECT_NE(r.detail.find("task verdict failed: verdict lost"), std::string::npos) << r.detail;
  EXPECT_FALSE(EpisodeSucceeded(r));
  EXPECT_GE(lost.stops, 1);
}

// A real arm has no episode control: no verdict, the runtime's outcome decides, and the hook
// still runs before the first command.
TEST(JudgedEpisode, WithoutEpisodeControlTheOutcomeDecides) {
  auto rt = Make();
  KinematicRobot robot;
  robot.object = 2;
  bool hook = false;
  JudgedEpisodeOptions options;
  options.after_reset = [&hook] { hook = true; };
  const EpisodeRecord r = RunJudgedEpisode(*rt, robot, 0, 7, options);
  EXPECT_TRUE(hook);
  EXPECT_FALSE(r.extra.contains("task_success"));
  EXPECT_EQ(EpisodeSucceeded(r), r.outcome == Outcome::kSuccess);
  EXPECT_EQ(r.outcome, Outcome::kSuccess) << r.detail;
}

// The run's scene seeds: base + 1000003 k in unsigned 64-bit arithmetic (what the Python
// protocol gets through _core.episode_seed); compile-time so the formula cannot drift silently.
TEST(JudgedEpisode, EpisodeSeedIsTheStridedFormulaModulo2To64) {
  static_assert(EpisodeSeed(7, 0) == 7);
  static_assert(EpisodeSeed(1000, 3) == 1000 + 3 * 1000003);
  EXPECT_EQ(EpisodeSeed(~std::uint64_t{0}, 1), 1000002u);  // wraps, as the deploy app always did
  EXPECT_NE(EpisodeSeed(0, 1), EpisodeSeed(1, 1));
}

}  // namespace
}  // namespace rarbot::runtime
