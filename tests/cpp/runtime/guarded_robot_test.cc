#include "rarbot/runtime/guarded_robot.h"

#include <gtest/gtest.h>

#include <atomic>
#include <chrono>
#include <condition_variable>
#include <csignal>
#include <cstdio>
#include <memory>
#include <mutex>
#include <stdexcept>
#include <string>
#include <thread>
#include <vector>

#include "rarbot/runtime/runtime.h"
#include "rarbot/runtime/safety.h"
#include "test_robot.h"

namespace rarbot::runtime {
namespace {

using Clock = std::chrono::steady_clock;
using testing::AnalyticAligner;
using testing::KinematicRobot;
using testing::MakeMemory;
using testing::OneHotEncoder;

double Since(Clock::time_point t0) {
  return std::chrono::duration<double>(Clock::now() - t0).count();
}

bool Contains(const std::string& s, const std::string& part) {
  return s.find(part) != std::string::npos;
}

// Where a hanging driver call sleeps until the test releases it. Shared (not a member of the
// robot): the code a released call runs touches only the gate, so a guard detached from a hung
// worker, and the robot, may be gone by then.
struct Gate {
  std::mutex m;
  std::condition_variable cv;
  bool released = false;
  std::atomic<int> entered{0}, returned{0};
  void Wait() {
    ++entered;
    std::unique_lock lk(m);
    cv.wait(lk, [&] { return released; });
  }
  void Release() {
    {
      std::lock_guard lk(m);
      released = true;
    }
    cv.notify_all();
  }
  // Releases the hung call and waits (bounded) until it has returned.
  void ReleaseAndDrain() {
    Release();
    const auto t0 = Clock::now();
    while (returned.load() < entered.load() && Since(t0) < 5.0)
      std::this_thread::sleep_for(std::chrono::milliseconds(1));
    std::this_thread::sleep_for(std::chrono::milliseconds(5));  // the worker's last steps
  }
};

// A kinematic robot whose chosen methods sleep on the gate (forever, until released), which
// records each stop() and the thread of every call.
class HangingRobot : public KinematicRobot {
 public:
  std::shared_ptr<Gate> gate = std::make_shared<Gate>();
  bool hang_move_by = false, hang_observe = false, hang_twist = false;
  int hang_move_by_from_call = 1;  // the n-th move_by hangs (and every one after)
  std::atomic<int> stop_calls{0};
  std::atomic<bool> in_call{false};
  std::atomic<bool> stopped_during_call{false};
  std::atomic<Clock::rep> first_stop_at{0};
  std::vector<std::thread::id> threads;
  int move_by_calls = 0;

  MoveResult move_by(const Pose4& d) override {
    threads.push_back(std::this_thread::get_id());
    if (hang_move_by && ++move_by_calls >= hang_move_by_from_call) return Hang();
    return KinematicRobot::move_by(d);
  }
  RgbdImage observe() override {
    threads.push_back(std::this_thread::get_id());
    if (hang_observe) {
      Hang();
      return {};
    }
    return KinematicRobot::observe();
  }
  MoveResult apply_twist(const Twist& t, double dt) override {
    threads.push_back(std::this_thread::get_id());
    if (hang_twist) return Hang();
    return KinematicRobot::apply_twist(t, dt);
  }
  Pose4 ee_pose() override {
    threads.push_back(std::this_thread::get_id());
    return KinematicRobot::ee_pose();
  }
  MoveResult move_to(const Pose4& target) override {
    threads.push_back(std::this_thread::get_id());
    return KinematicRobot::move_to(target);
  }
  void set_gripper(double command) override {
    threads.push_back(std::this_thread::get_id());
    KinematicRobot::set_gripper(command);
  }
  double now() override {
    threads.push_back(std::this_thread::get_id());
    return KinematicRobot::now();
  }
  // Called from the guard's waiting thread while another call may run on the worker.
  void stop() override {
    Clock::rep zero = 0;
    first_stop_at.compare_exchange_strong(zero, Clock::now().time_since_epoch().count());
    if (in_call.load()) stopped_during_call = true;
    ++stop_calls;
  }
  Clock::time_point FirstStopAt() const {
    return Clock::time_point(Clock::duration(first_stop_at.load()));
  }

 private:
  // Only the gate (a local copy) is touched after the wait: `this` may be gone by then.
  MoveResult Hang() {
    in_call = true;
    std::shared_ptr<Gate> g = gate;
    g->Wait();
    in_call = false;
    ++g->returned;
    return MoveResult::Ok();
  }
};

TEST(GuardedRobot, HangingMoveByTimesOutAndStops) {
  HangingRobot robot;
  robot.hang_move_by = true;
  {
    CallDeadlines d;
    d.motion_s = 0.2;
    GuardedRobot guard(robot, d);
    const auto t0 = Clock::now();
    const MoveResult r = guard.move_by({0.01, 0, 0, 0});
    const double elapsed = Since(t0);
    std::printf("[ measured ] hanging move_by returned after %.1f ms (deadline 200 ms)\n",
                1e3 * elapsed);
    EXPECT_FALSE(r.ok);
    EXPECT_TRUE(r.timed_out);
    EXPECT_EQ(r.reason, "watchdog: move_by did not return within 0.200 s; stop() called");
    EXPECT_GE(elapsed, 0.2);
    EXPECT_LT(elapsed, 0.2 + 0.1);
    EXPECT_EQ(robot.stop_calls.load(), 1);
    EXPECT_TRUE(robot.stopped_during_call.load());
    EXPECT_TRUE(guard.lost());
    EXPECT_EQ(guard.lost_reason(), r.reason);
    // The guard is destroyed while its worker is still inside move_by: detached, not joined.
  }
  robot.gate->ReleaseAndDrain();
  EXPECT_EQ(robot.gate->returned.load(), 1);
}

TEST(GuardedRobot, HangingObserveThrowsAndLaterCallsFailAtOnce) {
  HangingRobot robot;
  robot.hang_observe = true;
  {
    CallDeadlines d;
    d.observe_s = 0.15;
    GuardedRobot guard(robot, d);
    const auto t0 = Clock::now();
    try {
      guard.observe();
      ADD_FAILURE() << "observe() returned";
    } catch (const RobotCallTimeout& e) {
      EXPECT_STREQ(e.what(), "watchdog: observe did not return within 0.150 s; stop() called");
    }
    const double elapsed = Since(t0);
    std::printf("[ measured ] hanging observe threw after %.1f ms (deadline 150 ms)\n",
                1e3 * elapsed);
    EXPECT_GE(elapsed, 0.15);
    EXPECT_LT(elapsed, 0.15 + 0.1);
    EXPECT_EQ(robot.stop_calls.load(), 1);

    // Every later call fails at once, naming the method that hung; the driver is not called.
    const std::size_t calls_before = robot.threads.size();
    const auto t1 = Clock::now();
    try {
      guard.ee_pose();
      ADD_FAILURE() << "ee_pose() returned";
    } catch (const RobotCallTimeout& e) {
      EXPECT_TRUE(Contains(e.what(), "ee_pose not called")) << e.what();
      EXPECT_TRUE(Contains(e.what(), "observe did not return within 0.150 s")) << e.what();
    }
    EXPECT_THROW(guard.now(), RobotCallTimeout);
    EXPECT_THROW(guard.info(), RobotCallTimeout);
    EXPECT_THROW(guard.set_gripper(1.0), RobotCallTimeout);
    const MoveResult m = guard.move_to({0.3, 0.1, 0.3, 0.2});
    EXPECT_TRUE(m.timed_out);
    EXPECT_TRUE(Contains(m.reason, "move_to not called")) << m.reason;
    EXPECT_TRUE(Contains(m.reason, "observe")) << m.reason;
    const double later = Since(t1);
    std::printf("[ measured ] 5 calls on the lost guard took %.3f ms in all\n", 1e3 * later);
    EXPECT_LT(later, 0.02);
    EXPECT_EQ(robot.threads.size(), calls_before);
    // stop() still reaches the driver directly.
    guard.stop();
    EXPECT_EQ(robot.stop_calls.load(), 2);
  }
  robot.gate->ReleaseAndDrain();
}

TEST(GuardedRobot, HangingTwistTimesOutAfterDtPlusMargin) {
  HangingRobot robot;
  robot.hang_twist = true;
  {
    CallDeadlines d;
    d.twist_margin_s = 0.05;
    GuardedRobot guard(robot, d);
    const auto t0 = Clock::now();
    const MoveResult r = guard.apply_twist({}, 0.1);
    const double elapsed = Since(t0);
    EXPECT_TRUE(r.timed_out);
    EXPECT_EQ(r.reason, "watchdog: apply_twist did not return within 0.150 s; stop() called");
    EXPECT_GE(elapsed, 0.15);
    EXPECT_LT(elapsed, 0.15 + 0.1);
    EXPECT_EQ(robot.stop_calls.load(), 1);
  }
  robot.gate->ReleaseAndDrain();
}

// SIGINT / SIGTERM during a blocking move stops the arm now, not after the move.
TEST(GuardedRobot, InterruptDuringALongMoveStopsAtOnce) {
  ClearInterrupt();
  HangingRobot robot;
  robot.hang_move_by = true;
  CallDeadlines d;
  d.motion_s = 5.0;
  GuardedRobot guard(robot, d);
  std::atomic<Clock::rep> requested_at{0};
  std::thread interrupter([&] {
    while (robot.gate->entered.load() == 0)
      std::this_thread::sleep_for(std::chrono::milliseconds(1));
    std::this_thread::sleep_for(std::chrono::milliseconds(50));
    requested_at = Clock::now().time_since_epoch().count();
    RequestInterrupt();
    const auto t0 = Clock::now();
    while (robot.stop_calls.load() == 0 && Since(t0) < 2.0)
      std::this_thread::sleep_for(std::chrono::milliseconds(1));
    std::this_thread::sleep_for(std::chrono::milliseconds(50));  // the move is still blocked
    robot.gate->Release();  // the driver's move returns (stopped)
  });
  const auto t0 = Clock::now();
  const MoveResult r = guard.move_by({0.01, 0, 0, 0});
  const double elapsed = Since(t0);
  interrupter.join();
  const double latency_ms =
      std::chrono::duration<double, std::milli>(
          robot.FirstStopAt() - Clock::time_point(Clock::duration(requested_at.load())))
          .count();
  std::printf(
      "[ measured ] interrupt -> inner stop() in %.3f ms; the move returned after %.1f ms\n",
      latency_ms, 1e3 * elapsed);
  EXPECT_TRUE(r.ok) << r.reason;  // the call ran to its end: the driver said how it ended
  EXPECT_FALSE(r.timed_out);
  EXPECT_EQ(robot.stop_calls.load(), 1);  // once, not every poll
  EXPECT_TRUE(robot.stopped_during_call.load());
  EXPECT_GE(latency_ms, 0.0);
  EXPECT_LT(latency_ms, 20.0);
  EXPECT_LT(elapsed, 2.0);
  EXPECT_FALSE(guard.lost());
  ClearInterrupt();
  // The guard still works after an interrupt.
  EXPECT_TRUE(guard.move_to({0.3, 0.1, 0.3, 0.2}).ok);
}

class EchoControl : public EpisodeControl {
 public:
  std::uint64_t seed = 0;
  std::thread::id thread;
  void ResetEpisode(std::uint64_t s) override {
    seed = s;
    thread = std::this_thread::get_id();
  }
  TaskOutcome JudgeEpisode(bool settle, double settle_s) override {
    TaskOutcome o;
    o.success = settle;
    o.progress = settle_s;
    o.detail = "judged";
    return o;
  }
};

// Every call forwards its arguments and values unchanged, the driver's exceptions too.
class EchoRobot : public KinematicRobot {
 public:
  int connects = 0, disconnects = 0;
  EchoControl control;
  bool throw_on_ee_pose = false;
  void connect() override { ++connects; }
  void disconnect() override { ++disconnects; }
  RobotInfo info() override {
    RobotInfo i;
    i.driver = "echo";
    i.image_height = 480;
    i.image_width = 640;
    i.workspace_min = Vec3(-1, -2, -3);
    i.capabilities = {"gripper", "teach_mode"};
    return i;
  }
  EpisodeControl* episode_control() override { return &control; }
  Pose4 ee_pose() override {
    if (throw_on_ee_pose) throw std::runtime_error("encoder fault (test)");
    return KinematicRobot::ee_pose();
  }
  MoveResult move_to(const Pose4& target) override {
    MoveResult r = KinematicRobot::move_to(target);
    r.executed_pose = Pose4{target.x, target.y, target.z - 0.001, target.theta};
    return r;
  }
  MoveResult apply_twist(const Twist& t, double dt) override {
    MoveResult r = KinematicRobot::apply_twist(t, dt);
    r.executed_twist = t;
    return r;
  }
};

TEST(GuardedRobot, ForwardsValuesUnchanged) {
  EchoRobot robot;
  robot.simulated_clock = true;
  robot.clock = 123.25;
  GuardedRobot guard(robot);
  guard.connect();
  EXPECT_EQ(robot.connects, 1);
  const RobotInfo info = guard.info();
  EXPECT_EQ(info.driver, "echo");
  EXPECT_EQ(info.image_height, 480);
  EXPECT_EQ(info.image_width, 640);
  ASSERT_TRUE(info.workspace_min.has_value());
  EXPECT_EQ(info.workspace_min->z(), -3);
  EXPECT_TRUE(info.Has("teach_mode"));
  EXPECT_EQ(guard.now(), 123.25);
  const Pose4 p = guard.ee_pose();
  EXPECT_EQ(p.x, robot.pose.x);
  EXPECT_EQ(p.theta, robot.pose.theta);
  const RgbdImage img = guard.observe();
  const RgbdImage want = testing::EncodeView(robot.pose, robot.object);
  EXPECT_EQ(img.height, want.height);
  EXPECT_EQ(img.depth, want.depth);
  EXPECT_EQ(img.rgb, want.rgb);
  const MoveResult m = guard.move_to({0.31, 0.12, 0.29, 0.1});
  EXPECT_TRUE(m.ok);
  ASSERT_TRUE(m.executed_pose.has_value());
  EXPECT_DOUBLE_EQ(m.executed_pose->z, 0.289);
  EXPECT_DOUBLE_EQ(robot.pose.x, 0.31);
  const Pose4 expected = ApplyDisplacement(robot.pose, {0.01, 0, 0, 0});
  const MoveResult b = guard.move_by({0.01, 0, 0, 0});  // the default: move_to(ee_pose (+) d)
  EXPECT_TRUE(b.ok);
  EXPECT_NEAR(robot.pose.x, expected.x, 1e-12);
  EXPECT_NEAR(robot.pose.y, expected.y, 1e-12);
  Twist t;
  t.v = Vec3(0.01, 0.02, 0.03);
  const MoveResult tw = guard.apply_twist(t, 0.05);
  ASSERT_TRUE(tw.executed_twist.has_value());
  EXPECT_EQ(tw.executed_twist->v, t.v);
  ASSERT_EQ(robot.twists.size(), 1u);
  EXPECT_EQ(robot.twists[0].v, t.v);
  guard.set_gripper(0.75);
  ASSERT_EQ(robot.gripper_commands.size(), 1u);
  EXPECT_EQ(robot.gripper_commands[0], 0.75);
  robot.fail_moves = true;
  const MoveResult f = guard.move_to({0.3, 0.1, 0.3, 0.2});
  EXPECT_FALSE(f.ok);
  EXPECT_FALSE(f.timed_out);
  EXPECT_EQ(f.reason, "unreachable (test)");
  // The driver's exception reaches the caller as it was thrown, and the guard stays usable.
  robot.throw_on_ee_pose = true;
  try {
    guard.ee_pose();
    ADD_FAILURE() << "ee_pose() returned";
  } catch (const RobotCallTimeout&) {
    ADD_FAILURE() << "a driver exception became a timeout";
  } catch (const std::runtime_error& e) {
    EXPECT_STREQ(e.what(), "encoder fault (test)");
  }
  robot.throw_on_ee_pose = false;
  EXPECT_FALSE(guard.lost());
  EXPECT_NO_THROW(guard.ee_pose());
  // Episode control goes through the guard too.
  EpisodeControl* control = guard.episode_control();
  ASSERT_NE(control, nullptr);
  EXPECT_NE(control, &robot.control);
  control->ResetEpisode(42);
  EXPECT_EQ(robot.control.seed, 42u);
  EXPECT_EQ(robot.control.thread, guard.worker_id());
  const TaskOutcome o = control->JudgeEpisode(true, 1.5);
  EXPECT_TRUE(o.success);
  EXPECT_EQ(o.progress, 1.5);
  EXPECT_EQ(o.detail, "judged");
  guard.stop();
  EXPECT_EQ(robot.stops, 1);
  guard.disconnect();
  EXPECT_EQ(robot.disconnects, 1);
  KinematicRobot plain;
  GuardedRobot plain_guard(plain);
  EXPECT_EQ(plain_guard.episode_control(), nullptr);
}

TEST(GuardedRobot, EveryCallRunsOnTheSameWorkerThread) {
  HangingRobot robot;
  GuardedRobot guard(robot);
  std::thread other([&] { guard.ee_pose(); });  // calls from another thread too
  other.join();
  guard.observe();
  guard.ee_pose();
  guard.move_to({0.3, 0.1, 0.3, 0.2});
  guard.move_by({0.01, 0, 0, 0});
  guard.apply_twist({}, 0.01);
  guard.set_gripper(1.0);
  guard.now();
  ASSERT_GE(robot.threads.size(), 8u);
  EXPECT_NE(guard.worker_id(), std::this_thread::get_id());
  for (const std::thread::id& id : robot.threads) EXPECT_EQ(id, guard.worker_id());
}

TEST(GuardedRobot, StopForwardsDirectlyAndNeverThrows) {
  class BadStop : public HangingRobot {
    void stop() override {
      HangingRobot::stop();
      throw std::runtime_error("driver bug");
    }
  } robot;
  robot.hang_move_by = true;
  {
    CallDeadlines d;
    d.motion_s = 0.05;
    GuardedRobot guard(robot, d);
    EXPECT_NO_THROW(guard.stop());
    EXPECT_EQ(robot.stop_calls.load(), 1);
    EXPECT_TRUE(guard.move_by({}).timed_out);  // its stop() throws: still a timeout result
    EXPECT_EQ(robot.stop_calls.load(), 2);
    EXPECT_NO_THROW(guard.stop());  // while the worker hangs: not queued behind it
    EXPECT_EQ(robot.stop_calls.load(), 3);
  }
  robot.gate->ReleaseAndDrain();
}

TEST(GuardedRobot, DeadlinesAreValidatedNamingTheField) {
  KinematicRobot robot;
  CallDeadlines d;
  d.observe_s = 0;
  try {
    GuardedRobot guard(robot, d);
    ADD_FAILURE() << "accepted observe_s = 0";
  } catch (const std::invalid_argument& e) {
    EXPECT_TRUE(Contains(e.what(), "CallDeadlines.observe_s")) << e.what();
  }
  d = {};
  d.twist_margin_s = std::nan("");
  EXPECT_THROW(ValidateCallDeadlines(d), std::invalid_argument);
  RuntimeConfig c;
  c.deadlines.motion_s = -1;
  try {
    ValidateRuntimeConfig(c);
    ADD_FAILURE() << "accepted motion_s = -1";
  } catch (const std::invalid_argument& e) {
    EXPECT_TRUE(Contains(e.what(), "CallDeadlines.motion_s")) << e.what();
  }
  EXPECT_NO_THROW(ValidateCallDeadlines({}));
}

std::unique_ptr<Runtime> MakeRuntime(RuntimeConfig config) {
  return std::make_unique<Runtime>(std::make_shared<OneHotEncoder>(3),
                                   std::make_shared<AnalyticAligner>(), MakeMemory(3, 8), config);
}

// A driver method that sleeps forever: the episode ends watchdog within the deadline, the
// method named, the arm stopped.
TEST(GuardedRobot, RuntimeEpisodeWithAHangingMoveByEndsWatchdog) {
  HangingRobot robot;
  robot.object = 1;
  robot.hang_move_by = true;
  robot.hang_move_by_from_call = 2;  // the first alignment step moves, the second hangs
  RuntimeConfig c;
  c.deadlines.motion_s = 0.3;
  auto rt = MakeRuntime(c);
  const auto t0 = Clock::now();
  const EpisodeRecord r = rt->RunEpisode(robot, 3);
  const double elapsed = Since(t0);
  std::printf(
      "[ measured ] episode with a hanging move_by ended %s after %.1f ms (deadline 300 "
      "ms)\n",
      std::string(OutcomeName(r.outcome)).c_str(), 1e3 * elapsed);
  EXPECT_EQ(r.outcome, Outcome::kWatchdog) << r.detail;
  EXPECT_TRUE(Contains(r.detail, "move_by")) << r.detail;
  EXPECT_TRUE(Contains(r.detail, "did not return within 0.300 s")) << r.detail;
  EXPECT_GE(robot.stop_calls.load(), 1);
  EXPECT_TRUE(robot.stopped_during_call.load());
  EXPECT_EQ(robot.moves, 1);
  EXPECT_FALSE(r.aligned);
  EXPECT_LT(elapsed, 0.3 + 0.5);
  robot.gate->ReleaseAndDrain();
}

TEST(GuardedRobot, RuntimeEpisodeWithAHangingObserveEndsWatchdog) {
  HangingRobot robot;
  robot.hang_observe = true;
  RuntimeConfig c;
  c.deadlines.observe_s = 0.2;
  auto rt = MakeRuntime(c);
  const auto t0 = Clock::now();
  const EpisodeRecord r = rt->RunEpisode(robot);
  EXPECT_LT(Since(t0), 0.2 + 0.5);
  EXPECT_EQ(r.outcome, Outcome::kWatchdog) << r.detail;
  EXPECT_TRUE(Contains(r.detail, "observe")) << r.detail;
  EXPECT_GE(robot.stop_calls.load(), 1);
  robot.gate->ReleaseAndDrain();
}

TEST(GuardedRobot, RuntimeEpisodeWithAHangingTwistEndsWatchdog) {
  HangingRobot robot;
  robot.object = 2;
  robot.hang_twist = true;
  RuntimeConfig c;
  c.deadlines.twist_margin_s = 0.1;
  auto rt = MakeRuntime(c);
  const EpisodeRecord r = rt->RunEpisode(robot);
  EXPECT_EQ(r.outcome, Outcome::kWatchdog) << r.detail;
  EXPECT_TRUE(r.aligned);
  EXPECT_TRUE(Contains(r.detail, "apply_twist")) << r.detail;
  EXPECT_TRUE(Contains(r.detail, "replay step 0")) << r.detail;
  EXPECT_GE(robot.stop_calls.load(), 1);
  robot.gate->ReleaseAndDrain();
}

TEST(GuardedRobot, RuntimeRunsTheEpisodeOnTheWorkerUnlessDisabled) {
  for (const bool guarded : {true, false}) {
    HangingRobot robot;
    RuntimeConfig c;
    c.guard_calls = guarded;
    auto rt = MakeRuntime(c);
    const EpisodeRecord r = rt->RunEpisode(robot);
    ASSERT_EQ(r.outcome, Outcome::kSuccess) << r.detail;
    ASSERT_FALSE(robot.threads.empty());
    for (const std::thread::id& id : robot.threads)
      EXPECT_EQ(id == std::this_thread::get_id(), !guarded);
    EXPECT_EQ(robot.stop_calls.load(), 0);
  }
}

// SIGTERM (a supervisor's kill) sets the interrupt flag like SIGINT; both handlers restored.
TEST(GuardedSignals, SigtermSetsTheInterruptFlag) {
  ClearInterrupt();
  const bool was_installed = SigintHandlerInstalled();
  ASSERT_TRUE(InstallSigintHandler());
  std::raise(SIGTERM);
  EXPECT_TRUE(InterruptRequested());
  ClearInterrupt();
  std::raise(SIGINT);
  EXPECT_TRUE(InterruptRequested());
  ClearInterrupt();
  if (!was_installed) {
    RestoreSigintHandler();
    struct sigaction now {};
    ASSERT_EQ(sigaction(SIGTERM, nullptr, &now), 0);
    EXPECT_EQ(now.sa_handler, SIG_DFL);
    ASSERT_EQ(sigaction(SIGINT, nullptr, &now), 0);
    EXPECT_EQ(now.sa_handler, SIG_DFL);
  }
}

}  // namespace
}  // namespace rarbot::runtime
