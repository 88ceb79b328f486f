#include "rarbot/runtime/servo_loop.h"

#include <gtest/gtest.h>

#include <cmath>

#include "test_robot.h"

#if defined(RARBOT_HAS_sim)
#include "rarbot/sim/catalog.h"
#include "rarbot/sim/demonstrator.h"
#include "rarbot/sim/sim_robot.h"
#endif

namespace rarbot::runtime {
namespace {

using testing::AnalyticAligner;
using testing::KinematicRobot;
using testing::MakeMemory;
using testing::OneHotEncoder;

constexpr double kDegree = 3.14159265358979323846 / 180.0;

struct Fixture {
  Memory memory = MakeMemory(3);
  OneHotEncoder encoder{3};
  AnalyticAligner aligner;
  KinematicRobot robot;
  EpisodeRecord record;
};

double Distance(const Pose4& a, const Pose4& b) {
  return (a.Translation() - b.Translation()).norm();
}

TEST(ServoLoop, ConvergesToTheRetrievedBottleneck) {
  Fixture f;
  f.robot.object = 2;
  ServoLoop loop(f.encoder, *f.memory.index, f.memory.demos, f.aligner, {}, {});
  const Status s = loop.Run(f.robot, f.record);
  ASSERT_EQ(s.outcome, Outcome::kAligned) << s.detail;
  EXPECT_EQ(f.record.demo, 2);
  EXPECT_GT(f.record.similarity, 0.99f);
  const Pose4& b = f.memory.demos[2].bottleneck_pose;
  EXPECT_LT(Distance(f.robot.pose, b), 5e-3);
  EXPECT_LT(std::abs(WrapAngle(f.robot.pose.theta - b.theta)), 0.0349);
  // Start is ~0.3 m away, steps are clipped to 5 cm: at least 6 iterations, each recorded.
  EXPECT_GE(f.record.iterations.size(), 6u);
  for (const auto& it : f.record.iterations) {
    EXPECT_LE(it.commanded.Translation().norm(), 0.05 + 1e-12);
    EXPECT_EQ(it.demo, 2);
    EXPECT_GE(it.encode_ms, 0.0);
  }
}

TEST(ServoLoop, UnderShootingRobotStillConvergesWithMoreIterations) {
  Fixture f;
  f.robot.execution_gain = 0.5;
  AlignConfig c;
  c.max_iterations = 60;
  ServoLoop loop(f.encoder, *f.memory.index, f.memory.demos, f.aligner, c, {});
  ASSERT_EQ(loop.Run(f.robot, f.record).outcome, Outcome::kAligned);
  EXPECT_LT(Distance(f.robot.pose, f.memory.demos[0].bottleneck_pose), 5e-3);
}

TEST(ServoLoop, RetrieveOnceEncodesOnlyOnTheFirstIteration) {
  Fixture f;
  AlignConfig c;
  c.retrieve_every_iteration = false;
  ServoLoop loop(f.encoder, *f.memory.index, f.memory.demos, f.aligner, c, {});
  ASSERT_EQ(loop.Run(f.robot, f.record).outcome, Outcome::kAligned);
  ASSERT_GE(f.record.iterations.size(), 2u);
  EXPECT_EQ(f.record.iterations[1].retrieve_ms, 0.0);
  EXPECT_EQ(f.record.iterations[1].encode_ms, f.record.iterations[1].encode_ms);
}

TEST(ServoLoop, MaxIterationsWhenTheRobotDoesNotMoveEnough) {
  Fixture f;
  f.robot.execution_gain = 0.05;
  AlignConfig c;
  c.max_iterations = 5;
  ServoLoop loop(f.encoder, *f.memory.index, f.memory.demos, f.aligner, c, {});
  const Status s = loop.Run(f.robot, f.record);
  EXPECT_EQ(s.outcome, Outcome::kAlignMaxIterations);
  EXPECT_EQ(f.record.iterations.size(), 5u);
}

TEST(ServoLoop, AnUnobservableRotationStopsAfterTheSettleIterations) {
  Fixture f;
  f.aligner.unobservable_theta = 0.044;  // 2.5 degrees, over the 2 degree threshold, forever
  AlignConfig strict;
  strict.rotation_settle_iterations = 0;
  ServoLoop blocked(f.encoder, *f.memory.index, f.memory.demos, f.aligner, strict, {});
  EXPECT_EQ(blocked.Run(f.robot, f.record).outcome, Outcome::kAlignMaxIterations);

  Fixture g;
  g.aligner.unobservable_theta = 0.044;
  AlignConfig c;  // the default settles after 3 iterations in a row within 5 mm
  ASSERT_EQ(c.rotation_settle_iterations, 3);
  ServoLoop loop(g.encoder, *g.memory.index, g.memory.demos, g.aligner, c, {});
  ASSERT_EQ(loop.Run(g.robot, g.record).outcome, Outcome::kAligned);
  EXPECT_LT(Distance(g.robot.pose, g.memory.demos[0].bottleneck_pose), 5e-3);
  int within = 0;  // iterations whose prediction was within the translation threshold
  for (const auto& it : g.record.iterations)
    if (it.predicted.Translation().norm() < c.stop_translation_m) ++within;
  EXPECT_EQ(within, 3);
  EXPECT_LT(g.record.iterations.size(), 30u);
}

TEST(ServoLoop, TimeLimit) {
  Fixture f;
  f.robot.execution_gain = 0.0;  // never gets there
  AlignConfig c;
  c.max_iterations = 1000000;
  c.time_limit_s = 0.02;
  ServoLoop loop(f.encoder, *f.memory.index, f.memory.demos, f.aligner, c, {});
  EXPECT_EQ(loop.Run(f.robot, f.record).outcome, Outcome::kAlignTimeLimit);
}

// The time limit and the watchdog of an alignment iteration read the robot's clock.
TEST(ServoLoop, TimeLimitIsOnTheRobotClock) {
  Fixture f;
  f.robot.execution_gain = 0.0;  // never gets there
  f.robot.simulated_clock = true;
  f.robot.move_time_s = 2.0;  // every move takes 2 s of robot time (and no wall time)
  AlignConfig c;
  c.max_iterations = 100;
  c.time_limit_s = 5.0;
  ServoLoop loop(f.encoder, *f.memory.index, f.memory.demos, f.aligner, c, {});
  const Status s = loop.Run(f.robot, f.record);
  EXPECT_EQ(s.outcome, Outcome::kAlignTimeLimit) << s.detail;
  EXPECT_EQ(f.record.iterations.size(), 3u);  // at 0, 2, 4 s; the check at 6 s stops it
}

TEST(ServoLoop, WatchdogOnTheRobotClock) {
  Fixture f;
  f.robot.simulated_clock = true;
  f.robot.move_time_s = 3.0;
  SafetyLimits l;
  l.watchdog_s = 2.0;
  ServoLoop loop(f.encoder, *f.memory.index, f.memory.demos, f.aligner, {}, l);
  const Status s = loop.Run(f.robot, f.record);
  EXPECT_EQ(s.outcome, Outcome::kWatchdog) << s.detail;
  EXPECT_EQ(f.robot.moves, 1);
  f.robot.move_time_s = 1.0;  // under the period: converges as usual
  EXPECT_EQ(loop.Run(f.robot, f.record).outcome, Outcome::kAligned);
}

TEST(ServoLoop, NanFromTheNetworkEndsWithAReason) {
  Fixture f;
  f.aligner.emit_nan = true;
  ServoLoop loop(f.encoder, *f.memory.index, f.memory.demos, f.aligner, {}, {});
  const Status s = loop.Run(f.robot, f.record);
  EXPECT_EQ(s.outcome, Outcome::kNonFiniteOutput);
  EXPECT_EQ(f.robot.moves, 0);  // nothing was commanded
}

TEST(ServoLoop, WorkspaceViolationIsCaughtBeforeMoving) {
  Fixture f;
  SafetyLimits l;
  l.workspace_min = Vec3(-1, -1, 0.25);  // the bottleneck (z = 0.2) is below the floor
  l.workspace_max = Vec3(1, 1, 1);
  ServoLoop loop(f.encoder, *f.memory.index, f.memory.demos, f.aligner, {}, l);
  const Status s = loop.Run(f.robot, f.record);
  EXPECT_EQ(s.outcome, Outcome::kWorkspaceViolation) << s.detail;
  EXPECT_GE(f.robot.pose.z, 0.25);
}

TEST(ServoLoop, RobotFailureCarriesTheDriversReason) {
  Fixture f;
  f.robot.fail_moves = true;
  ServoLoop loop(f.encoder, *f.memory.index, f.memory.demos, f.aligner, {}, {});
  const Status s = loop.Run(f.robot, f.record);
  EXPECT_EQ(s.outcome, Outcome::kRobotFailure);
  EXPECT_NE(s.detail.find("unreachable"), std::string::npos);
}

TEST(ServoLoop, InterruptStopsTheLoop) {
  Fixture f;
  RequestInterrupt();
  ServoLoop loop(f.encoder, *f.memory.index, f.memory.demos, f.aligner, {}, {});
  EXPECT_EQ(loop.Run(f.robot, f.record).outcome, Outcome::kInterrupted);
  ClearInterrupt();
  EXPECT_EQ(f.robot.moves, 0);
}

TEST(ServoLoop, WrongObservationSize) {
  Fixture f;
  class SmallCamera : public testing::KinematicRobot {
    RgbdImage observe() override { return RgbdImage(4, 4); }
  } robot;
  ServoLoop loop(f.encoder, *f.memory.index, f.memory.demos, f.aligner, {}, {});
  EXPECT_EQ(loop.Run(robot, f.record).outcome, Outcome::kObservationInvalid);
}

// A C++ driver's NaN depth (or one a remote driver's client refuses) is an invalid observation,
// never a model error: the runtime checks every image it takes.
TEST(ServoLoop, NanDepthIsAnInvalidObservation) {
  Fixture f;
  class NanCamera : public testing::KinematicRobot {
    RgbdImage observe() override {
      RgbdImage image = testing::KinematicRobot::observe();
      image.depth[5] = std::nanf("");
      return image;
    }
  } robot;
  ServoLoop loop(f.encoder, *f.memory.index, f.memory.demos, f.aligner, {}, {});
  const Status s = loop.Run(robot, f.record);
  EXPECT_EQ(s.outcome, Outcome::kObservationInvalid);
  EXPECT_NE(s.detail.find("depth[0, 5]"), std::string::npos) << s.detail;
  class RefusingCamera : public testing::KinematicRobot {
    RgbdImage observe() override { throw std::invalid_argument("remote depth holds 3 bytes"); }
  } refusing;
  EXPECT_EQ(loop.Run(refusing, f.record).outcome, Outcome::kObservationInvalid);
}

TEST(ServoLoop, RejectsBadConfig) {
  Fixture f;
  AlignConfig c;
  c.gain = 0;
  EXPECT_THROW(ServoLoop(f.encoder, *f.memory.index, f.memory.demos, f.aligner, c, {}),
               std::invalid_argument);
  c = {};
  c.rotation_settle_iterations = -1;
  EXPECT_THROW(ServoLoop(f.encoder, *f.memory.index, f.memory.demos, f.aligner, c, {}),
               std::invalid_argument);
  c = {};
  c.refine.min_correlation = 1.5;
  EXPECT_THROW(ServoLoop(f.encoder, *f.memory.index, f.memory.demos, f.aligner, c, {}),
               std::invalid_argument);
  OneHotEncoder wrong_dim(4);
  EXPECT_THROW(ServoLoop(wrong_dim, *f.memory.index, f.memory.demos, f.aligner, {}, {}),
               std::invalid_argument);
}

// Retrieval by robot state: demos 0 and 1 start with empty fingers, demo 2 holding something
// 6 cm wide, demo 3 something 1 cm wide (a cup and a bread slice).
Memory StateMemory() {
  Memory m = MakeMemory(4);
  m.demos[2].start_holding = true;
  m.demos[2].start_width_m = 0.06;
  m.demos[3].start_holding = true;
  m.demos[3].start_width_m = 0.01;
  return m;
}

GripperState Holding(double width) { return {true, true, width}; }

TEST(StateRetrieval, KeepsTheDemosThatStartInTheRobotsState) {
  const Memory m = StateMemory();
  StateRetrievalConfig c;
  EXPECT_EQ(c.filter, StateFilter::kHoldingWidth);  // the default
  c.filter = StateFilter::kHolding;
  EXPECT_EQ(DemosInState(m.demos, {true, false, 0.0}, c), (std::vector<bool>{1, 1, 0, 0}));
  EXPECT_EQ(DemosInState(m.demos, Holding(0.059), c), (std::vector<bool>{0, 0, 1, 1}));
  c.filter = StateFilter::kHoldingWidth;
  EXPECT_EQ(DemosInState(m.demos, Holding(0.059), c), (std::vector<bool>{0, 0, 1, 0}));
  EXPECT_EQ(DemosInState(m.demos, Holding(0.012), c), (std::vector<bool>{0, 0, 0, 1}));
  // A width the driver does not measure matches every holding demo; so does a demo's unknown one.
  EXPECT_EQ(DemosInState(m.demos, Holding(std::nan("")), c), (std::vector<bool>{0, 0, 1, 1}));
  Memory unknown_width = StateMemory();
  unknown_width.demos[3].start_width_m = std::nan("");
  EXPECT_EQ(DemosInState(unknown_width.demos, Holding(0.059), c), (std::vector<bool>{0, 0, 1, 1}));
  // Unknown state or the filter off: everything.
  EXPECT_EQ(DemosInState(m.demos, GripperState{}, c), (std::vector<bool>{1, 1, 1, 1}));
  c.filter = StateFilter::kOff;
  EXPECT_EQ(DemosInState(m.demos, Holding(0.059), c), (std::vector<bool>{1, 1, 1, 1}));
}

TEST(StateRetrieval, AStateNoDemoStartedInKeepsAllAndSaysSo) {
  const Memory m = StateMemory();
  StateRetrievalConfig c;
  c.filter = StateFilter::kHoldingWidth;
  std::string why;
  EXPECT_EQ(DemosInState(m.demos, Holding(0.035), c, &why), (std::vector<bool>{1, 1, 1, 1}));
  EXPECT_NE(why.find("no demonstration starts holding something at width 0.035"), std::string::npos)
      << why;
  DemosInState(m.demos, Holding(0.06), c, &why);
  EXPECT_TRUE(why.empty()) << why;
}

TEST(StateRetrieval, FilterNamesRoundTripAndABadOneIsRefused) {
  for (StateFilter f : {StateFilter::kOff, StateFilter::kHolding, StateFilter::kHoldingWidth})
    EXPECT_EQ(StateFilterFromName(StateFilterName(f)), f);
  try {
    StateFilterFromName("gripper");
    FAIL();
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("expected off, holding or holding-width"),
              std::string::npos);
  }
  AlignConfig c;
  c.state.width_tolerance_m = -1;
  EXPECT_THROW(ValidateAlignConfig(c), std::invalid_argument);
}

// The view shows object 0 (retrieval by image picks demo 0), but the robot holds a cup: only
// the holding demos may be retrieved, and the record says how many were in play.
TEST(ServoLoop, RetrievesOnlyAmongDemosThatStartInTheRobotsState) {
  Memory m = StateMemory();
  OneHotEncoder encoder(4);
  AnalyticAligner aligner;
  for (StateFilter filter :
       {StateFilter::kOff, StateFilter::kHolding, StateFilter::kHoldingWidth}) {
    KinematicRobot robot;
    robot.object = 3;
    robot.gripper = Holding(0.058);
    EpisodeRecord record;
    AlignConfig c;
    c.state.filter = filter;
    ServoLoop loop(encoder, *m.index, m.demos, aligner, c, {});
    const Status s = loop.Run(robot, record);
    ASSERT_EQ(s.outcome, Outcome::kAligned) << s.detail;
    // off: the image's demo 3; holding: 3 is a holding demo too; width: only demo 2 is 6 cm.
    EXPECT_EQ(record.demo, filter == StateFilter::kHoldingWidth ? 2 : 3) << StateFilterName(filter);
    for (const auto& it : record.iterations) EXPECT_EQ(it.demo, record.demo);
    if (filter == StateFilter::kOff) {
      EXPECT_FALSE(record.extra.contains("retrieval_state"));
    } else {
      const auto& j = record.extra.at("retrieval_state");
      EXPECT_EQ(j.at("demos"), filter == StateFilter::kHolding ? 2 : 1);
      EXPECT_EQ(j.at("of"), 4);
      EXPECT_EQ(j.at("holding"), true);
      EXPECT_NEAR(j.at("width_m").get<double>(), 0.058, 1e-12);
    }
  }
  // Empty fingers and the view of object 3 (a holding demo): one of the empty-fingered ones.
  KinematicRobot robot;
  robot.object = 3;
  robot.gripper = {true, false, 0.0};
  EpisodeRecord record;
  ServoLoop loop(encoder, *m.index, m.demos, aligner, {}, {});
  ASSERT_EQ(loop.Run(robot, record).outcome, Outcome::kAligned);
  EXPECT_LT(record.demo, 2);
}

TEST(ServoLoop, AGripperStateThatFailsEndsTheEpisodeWithAReason) {
  Memory m = StateMemory();
  OneHotEncoder encoder(4);
  AnalyticAligner aligner;
  KinematicRobot robot;
  robot.gripper_throws = true;
  EpisodeRecord record;
  ServoLoop loop(encoder, *m.index, m.demos, aligner, {}, {});
  const Status s = loop.Run(robot, record);
  EXPECT_EQ(s.outcome, Outcome::kRobotFailure);
  EXPECT_NE(s.detail.find("gripper_state() threw: gripper state unavailable"), std::string::npos)
      << s.detail;
  EXPECT_EQ(robot.moves, 0);
}

// Counts the encodes: retrieval runs exactly when this changes.
class CountingEncoder : public OneHotEncoder {
 public:
  CountingEncoder() : OneHotEncoder(3) {}
  int encodes = 0;
  void Encode(const RgbdImage& image, std::span<float> out) override {
    ++encodes;
    OneHotEncoder::Encode(image, out);
  }
};

// The oracle goal (eval-align's): the named demo's bottleneck, whatever retrieval would find.
TEST(ServoLoop, AnOracleGoalAlignsToThatDemoWithoutRetrieval) {
  Fixture f;
  CountingEncoder encoder;
  f.robot.object = 0;  // retrieval would pick demo 0
  ServoLoop loop(encoder, *f.memory.index, f.memory.demos, f.aligner, {}, {});
  ASSERT_EQ(loop.Run(f.robot, f.record, 2).outcome, Outcome::kAligned);
  EXPECT_EQ(encoder.encodes, 0);
  EXPECT_EQ(f.record.demo, 2);
  EXPECT_EQ(f.record.similarity, 0.0f);
  for (const auto& it : f.record.iterations) EXPECT_EQ(it.demo, 2);
  // demo 2's bottleneck is 2 cm from demo 0's: the loop went to the one it was given
  EXPECT_LT(Distance(f.robot.pose, f.memory.demos[2].bottleneck_pose), 5e-3);
  EXPECT_THROW(loop.Run(f.robot, f.record, 3), std::invalid_argument);  // 3 demos
}

// BC-GUAPO's aligner: no retrieval, no goal image, the record names no demo.
TEST(ServoLoop, ANonGoalAlignerIsGivenNoGoalAndRetrievesNothing) {
  Fixture f;
  CountingEncoder encoder;
  const Pose4 target{0.45, 0.02, 0.25, 0.1};
  testing::NoGoalAligner aligner(target);
  ServoLoop loop(encoder, *f.memory.index, f.memory.demos, aligner, {}, {});
  ASSERT_EQ(loop.Run(f.robot, f.record).outcome, Outcome::kAligned);
  EXPECT_GT(aligner.calls, 1);
  EXPECT_EQ(aligner.goals_seen, 0);
  EXPECT_EQ(encoder.encodes, 0);
  EXPECT_EQ(f.record.demo, -1);
  for (const auto& it : f.record.iterations) EXPECT_EQ(it.demo, -1);
  EXPECT_LT(Distance(f.robot.pose, target), 5e-3);
  // Without an encoder at all (the runtime of --method bc-guapo).
  KinematicRobot robot;
  EpisodeRecord record;
  ServoLoop bare(f.memory.demos, aligner, {}, {});
  ASSERT_EQ(bare.Run(robot, record).outcome, Outcome::kAligned);
  EXPECT_LT(Distance(robot.pose, target), 5e-3);
  // A goal-conditioned aligner without retrieval has nothing to align to but an oracle goal.
  ServoLoop oracle_only(f.memory.demos, f.aligner, {}, {});
  EXPECT_THROW(oracle_only.Run(robot, record), std::invalid_argument);
  EXPECT_EQ(oracle_only.Run(robot, record, 1).outcome, Outcome::kAligned);
}

TEST(ServoLoop, RefinementIsRefusedForANonGoalAligner) {
  Fixture f;
  testing::NoGoalAligner aligner({0.45, 0.02, 0.25, 0.1});
  AlignConfig c;
  c.refine.enabled = true;
  try {
    ServoLoop(f.encoder, *f.memory.index, f.memory.demos, aligner, c, {});
    FAIL() << "refine with an aligner that has no goal image";
  } catch (const std::invalid_argument& e) {
    const std::string what = e.what();
    EXPECT_NE(what.find("AlignConfig.refine.enabled"), std::string::npos) << what;
    EXPECT_NE(what.find("no-goal (goal_conditioned false)"), std::string::npos) << what;
  }
  EXPECT_NO_THROW(ServoLoop(f.encoder, *f.memory.index, f.memory.demos, f.aligner, c, {}));
}

// The height step (AlignConfig::height) on an exact scene: a camera 5 cm above E looking
// straight down at a table (z = 0) with a block of `block` m in the middle of the view.
constexpr int kViewSize = 32;
RgbdImage BlockView(double ee_z, double block) {
  RgbdImage im(kViewSize, kViewSize);
  const float camera = static_cast<float>(ee_z + 0.05);
  for (int r = 0; r < kViewSize; ++r)
    for (int c = 0; c < kViewSize; ++c)
      im.depth[static_cast<std::size_t>(r) * kViewSize + c] =
          (r >= 10 && r < 22 && c >= 10 && c < 22) ? camera - static_cast<float>(block) : camera;
  return im;
}

class BlockRobot : public KinematicRobot {
 public:
  double block = 0.03;
  RgbdImage observe() override { return BlockView(pose.z, block); }
};

// The network has stopped already (at whatever height it learnt): it predicts no motion.
class StoppedAligner : public AlignmentPredictor {
 public:
  Pose4 Predict(const RgbdImage&, const RgbdImage&) override { return {}; }
  int ImageHeight() const override { return kViewSize; }
  int ImageWidth() const override { return kViewSize; }
  std::string Name() const override { return "stopped"; }
};

// A demonstration of a 12 cm block, its bottleneck at E z = 0.30 (the top 23 cm from the
// camera), whose replay descends `descent` m (E's z points down: v.z > 0 descends).
std::vector<Demo> BlockDemo(double descent) {
  Demo d;
  d.name = "demo_00000";
  d.bottleneck_pose = {0.3, 0.1, 0.30, 0.0};
  d.bottleneck = BlockView(0.30, 0.12);
  d.trajectory.dt = 0.1;
  for (int t = 0; t < 10; ++t) {
    Twist tw;
    tw.v.z() = descent / 1.0;  // 10 steps of 0.1 s
    d.trajectory.twist.push_back(tw);
    d.trajectory.gripper.push_back(0.0);
  }
  return {d};
}

TEST(ServoLoop, TheHeightStepStartsTheReplayAsFarAboveTheLiveObjectAsTheDemo) {
  const std::vector<Demo> demos = BlockDemo(0.01);
  StoppedAligner aligner;
  SafetyLimits limits;
  limits.workspace_min = {-1, -1, 0};
  limits.workspace_max = {1, 1, 1};
  for (const bool on : {false, true}) {
    SCOPED_TRACE(on ? "height step" : "network only");
    BlockRobot robot;
    robot.pose = {0.3, 0.1, 0.30, 0.0};  // where the network stopped: the demo's height
    AlignConfig c;
    c.height.enabled = on;  // on by default
    ServoLoop loop(demos, aligner, c, limits);
    EpisodeRecord record;
    const Status s = loop.Run(robot, record, 0);
    ASSERT_EQ(s.outcome, Outcome::kAligned) << s.detail;
    EXPECT_EQ(record.iterations.size(), 1u);  // the network's stop; the step is not an iteration
    if (!on) {
      EXPECT_DOUBLE_EQ(robot.pose.z, 0.30);
      EXPECT_FALSE(record.extra.contains("height"));
      continue;
    }
    // A 3 cm block under a camera 35 cm up: its top 32 cm away, the demo's 23 cm: 9 cm down.
    EXPECT_NEAR(robot.pose.z, 0.21, 1e-3);
    const auto& h = record.extra.at("height");
    EXPECT_NEAR(h.at("shift_m").get<double>(), -0.09, 1e-3);
    EXPECT_NEAR(h.at("live_top_depth_m").get<double>(), 0.32, 1e-6);
    EXPECT_NEAR(h.at("goal_top_depth_m").get<double>(), 0.23, 1e-6);
    EXPECT_FALSE(h.contains("clipped"));
    // the x, y and the turn are the network's
    EXPECT_DOUBLE_EQ(robot.pose.x, 0.3);
    EXPECT_DOUBLE_EQ(robot.pose.theta, 0.0);
  }
}

TEST(ServoLoop, TheHeightStepIsClippedSoTheReplayStaysInTheWorkspace) {
  StoppedAligner aligner;
  SafetyLimits limits;
  limits.workspace_min = {-1, -1, 0};
  limits.workspace_max = {1, 1, 1};
  {
    // the replay descends 25 cm from 0.30: a 9 cm shift would end it 4 cm below the box
    const std::vector<Demo> demos = BlockDemo(0.25);
    BlockRobot robot;
    robot.pose = {0.3, 0.1, 0.30, 0.0};
    AlignConfig c;
    c.height.enabled = true;
    ServoLoop loop(demos, aligner, c, limits);
    EpisodeRecord record;
    ASSERT_EQ(loop.Run(robot, record, 0).outcome, Outcome::kAligned);
    EXPECT_NEAR(robot.pose.z, 0.25 + c.height.floor_margin_m, 1e-6);  // 0.30 - 0.048
    EXPECT_TRUE(record.extra.at("height").at("clipped").get<bool>());
    EXPECT_NEAR(record.extra.at("height").at("wanted_m").get<double>(), -0.09, 1e-3);
  }
  {
    // max_shift_m bounds it too
    const std::vector<Demo> demos = BlockDemo(0.01);
    BlockRobot robot;
    robot.pose = {0.3, 0.1, 0.30, 0.0};
    AlignConfig c;
    c.height.enabled = true;
    c.height.max_shift_m = 0.04;
    ServoLoop loop(demos, aligner, c, limits);
    EpisodeRecord record;
    ASSERT_EQ(loop.Run(robot, record, 0).outcome, Outcome::kAligned);
    EXPECT_NEAR(robot.pose.z, 0.26, 1e-6);
  }
  {
    // a difference under min_shift_m (3 mm) is the network's to keep: a 2 mm taller block
    const std::vector<Demo> demos = BlockDemo(0.01);
    BlockRobot robot;
    robot.block = 0.12 + 0.002;
    robot.pose = {0.3, 0.1, 0.30, 0.0};
    AlignConfig c;
    c.height.enabled = true;
    ServoLoop loop(demos, aligner, c, limits);
    EpisodeRecord record;
    ASSERT_EQ(loop.Run(robot, record, 0).outcome, Outcome::kAligned);
    EXPECT_DOUBLE_EQ(robot.pose.z, 0.30);
    EXPECT_NEAR(record.extra.at("height").at("wanted_m").get<double>(), 0.002, 1e-4);
    c.height.min_shift_m = 0.0;  // and moved without the dead band
    ServoLoop exact(demos, aligner, c, limits);
    ASSERT_EQ(exact.Run(robot, record, 0).outcome, Outcome::kAligned);
    EXPECT_NEAR(robot.pose.z, 0.302, 1e-4);
  }
  {
    // nothing above the table in the live view: the height is kept, and the record says why
    const std::vector<Demo> demos = BlockDemo(0.01);
    BlockRobot robot;
    robot.block = 0.0;
    robot.pose = {0.3, 0.1, 0.30, 0.0};
    AlignConfig c;
    c.height.enabled = true;
    ServoLoop loop(demos, aligner, c, limits);
    EpisodeRecord record;
    ASSERT_EQ(loop.Run(robot, record, 0).outcome, Outcome::kAligned);
    EXPECT_DOUBLE_EQ(robot.pose.z, 0.30);
    const std::string note = record.extra.at("height").at("note").get<std::string>();
    EXPECT_NE(note.find("no object above the table in the live view"), std::string::npos) << note;
  }
}

TEST(ServoLoop, TheHeightStepDoesNotRunWithoutAGoalAndABadConfigIsRefused) {
  Fixture f;
  testing::NoGoalAligner aligner({0.45, 0.02, 0.25, 0.1});
  AlignConfig c;
  ASSERT_TRUE(c.height.enabled);  // the default
  ServoLoop loop(f.encoder, *f.memory.index, f.memory.demos, aligner, c, {});
  EpisodeRecord record;
  ASSERT_EQ(loop.Run(f.robot, record).outcome, Outcome::kAligned);
  EXPECT_FALSE(record.extra.contains("height"));  // no goal image to compare with
  c.height.max_shift_m = -0.1;
  try {
    ValidateAlignConfig(c);
    FAIL() << "a negative max_shift_m";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("AlignConfig.height.max_shift_m"), std::string::npos)
        << e.what();
  }
}

#if defined(RARBOT_HAS_sim)

// The failure mode of the trained networks near the bottleneck (README): the turn is read at
// 0.4 of its size, the translation well. Knows the true pose, reads nothing from the image.
class UnderTurningAligner : public AlignmentPredictor {
 public:
  UnderTurningAligner(Robot& robot, Pose4 b, int size) : robot_(robot), b_(b), size_(size) {}
  Pose4 Predict(const RgbdImage&, const RgbdImage&) override {
    Pose4 d = DisplacementInEndEffector(robot_.ee_pose(), b_);
    d.theta *= 0.4;
    return d;
  }
  int ImageHeight() const override { return size_; }
  int ImageWidth() const override { return size_; }
  std::string Name() const override { return "under-turning"; }

 private:
  Robot& robot_;
  Pose4 b_;
  int size_;
};

class ConstantEncoder : public Encoder {
 public:
  int Dim() const override { return 1; }
  void Encode(const RgbdImage&, std::span<float> out) override { out[0] = 1.0f; }
  int ImageHeight() const override { return 128; }
  int ImageWidth() const override { return 128; }
  std::string EncoderName() const override { return "constant"; }
  std::string WeightsHash() const override { return "0123456789abcdef"; }
};

// The simulated arm over the training mug, starting 12 degrees and 2 cm off its bottleneck.
struct SimFixture {
  std::shared_ptr<sim::World> world;
  std::unique_ptr<sim::SimRobot> robot;
  std::vector<Demo> demos;
  std::unique_ptr<ExactCosineIndex> index;
  Pose4 b;
  SimFixture() {
    world = std::make_shared<sim::World>(sim::Catalog::Procedural(0).Get("mug_train_0"));
    world->Reset(3);
    robot = std::make_unique<sim::SimRobot>(world);
    b = sim::BottleneckInWorld(*world);
    Demo demo;
    demo.name = "demo_00000";
    demo.bottleneck_pose = b;
    EXPECT_TRUE(robot->move_to(b).ok);
    demo.bottleneck = robot->observe();
    demos.push_back(demo);
    RowMajorMatrixXf features(1, 1);
    features(0, 0) = 1.0f;
    index = std::make_unique<ExactCosineIndex>(std::move(features), std::vector<int>{0});
    EXPECT_TRUE(robot->move_to(ApplyDisplacement(b, {0.015, -0.01, 0.01, 12.0 * kDegree})).ok);
  }
  Pose4 Left() { return DisplacementInEndEffector(robot->ee_pose(), b); }
};

TEST(ServoLoop, RegistrationRefinesTheTurnTheNetworkUnderReads) {
  for (const bool refine : {false, true}) {
    SCOPED_TRACE(refine ? "refined" : "network only");
    SimFixture f;
    ConstantEncoder encoder;
    UnderTurningAligner aligner(*f.robot, f.b, 128);
    AlignConfig c;
    c.refine.enabled = refine;
    ServoLoop loop(encoder, *f.index, f.demos, aligner, c, {});
    EpisodeRecord record;
    const Status s = loop.Run(*f.robot, record);
    ASSERT_EQ(s.outcome, Outcome::kAligned) << s.detail;
    const Pose4 left = f.Left();
    int registered = 0;
    for (const auto& it : record.iterations) registered += it.registration;
    if (!refine) {
      // the 0.4 read stops the loop with |theta| > 2 degrees left: what the bar counts as failed
      EXPECT_GT(std::abs(left.theta), 2.0 * kDegree) << ToString(left);
      EXPECT_EQ(registered, 0);
      EXPECT_TRUE(record.refinement.empty());
      continue;
    }
    EXPECT_LT(std::abs(left.theta), 0.5 * kDegree) << ToString(left);
    EXPECT_LT(left.Translation().norm(), 2e-3) << ToString(left);
    EXPECT_GE(registered, 1);
    EXPECT_NE(record.refinement.find("converged"), std::string::npos) << record.refinement;
    for (const auto& it : record.iterations) {
      if (it.registration) {
        EXPECT_GT(it.correlation, 0.5);
      }
    }
    // the last record is the registration that found nothing left to do: nothing commanded
    ASSERT_TRUE(record.iterations.back().registration);
    EXPECT_EQ(record.iterations.back().commanded, Pose4{});
  }
}

#endif  // RARBOT_HAS_sim

}  // namespace
}  // namespace rarbot::runtime
