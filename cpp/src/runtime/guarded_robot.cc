#include "rarbot/runtime/guarded_robot.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <condition_variable>
#include <cstdint>
#include <cstdio>
#include <exception>
#include <functional>
#include <optional>
#include <stdexcept>
#include <type_traits>
#include <utility>

#include "rarbot/runtime/safety.h"

namespace rarbot::runtime {

using Clock = std::chrono::steady_clock;

// Everything the worker touches. Owned jointly by the guard and the worker thread, so that a
// worker detached inside a hung call outlives the guard safely.
struct GuardedRobot::State {
  std::mutex m;
  std::condition_variable work_cv;  // the worker waits for a task (or quit)
  std::condition_variable done_cv;  // the caller waits for the task to finish
  std::function<void()> task;       // the pending call; empty when none
  std::uint64_t submitted = 0, finished = 0;
  bool quit = false;
  bool lost = false;
  std::string lost_reason;  // why the guard is lost (the hung method and its deadline)
  std::string hung_method;
  double hung_deadline_s = 0;
};

namespace {

// How often the waiting thread looks at the interrupt flag while a call runs.
constexpr auto kPollPeriod = std::chrono::milliseconds(2);

void StopQuietly(Robot& robot) {
  try {
    robot.stop();
  } catch (...) {  // stop() must never throw; a driver that does must not crash the runtime
  }
}

void WorkerLoop(std::shared_ptr<GuardedRobot::State> s) {
  std::unique_lock lk(s->m);
  for (;;) {
    s->work_cv.wait(lk, [&] { return s->quit || s->task; });
    if (s->quit) return;
    std::function<void()> task = std::move(s->task);
    s->task = nullptr;
    lk.unlock();
    task();  // catches the driver's exceptions itself
    task = nullptr;
    lk.lock();
    ++s->finished;
    s->done_cv.notify_all();
  }
}

std::string Seconds(double s) {
  char buf[64];
  std::snprintf(buf, sizeof buf, "%.3f s", s);
  return buf;
}

// The value a forwarded call produced, or the exception it threw. Shared with the task, so a
// call that returns after its caller gave up writes here, not into a dead stack frame.
template <class T>
struct Slot {
  std::conditional_t<std::is_void_v<T>, bool, std::optional<T>> value{};
  std::exception_ptr error;
};

}  // namespace

void ValidateCallDeadlines(const CallDeadlines& d) {
  auto positive = [](double v, const char* field) {
    if (!(std::isfinite(v) && v > 0.0))
      throw std::invalid_argument(std::string("CallDeadlines.") + field + " = " +
                                  std::to_string(v) + " (expected a finite number of seconds > 0)");
  };
  positive(d.query_s, "query_s");
  positive(d.observe_s, "observe_s");
  positive(d.motion_s, "motion_s");
  positive(d.twist_margin_s, "twist_margin_s");
}

GuardedRobot::GuardedRobot(Robot& inner, CallDeadlines deadlines)
    : inner_(inner), deadlines_(deadlines), state_(std::make_shared<State>()) {
  ValidateCallDeadlines(deadlines_);
  worker_ = std::thread(WorkerLoop, state_);
  worker_id_ = worker_.get_id();
}

GuardedRobot::~GuardedRobot() {
  bool hung = false;
  {
    std::lock_guard lk(state_->m);
    state_->quit = true;
    hung = state_->finished < state_->submitted;
  }
  state_->work_cv.notify_all();
  // A worker still inside a driver call cannot be joined (it may never return): it is detached
  // and exits when the call returns, touching only its shared State.
  if (hung)
    worker_.detach();
  else
    worker_.join();
}

// Runs fn() on the worker and returns its value (rethrows its exception). Throws
// RobotCallTimeout when the deadline passes (the guard is then lost) or was lost before.
template <class T, class F>
T GuardedRobot::Call(const char* method, double deadline_s, F&& fn) {
  std::lock_guard call(call_mutex_);
  auto slot = std::make_shared<Slot<T>>();
  std::unique_lock lk(state_->m);
  if (state_->lost)
    throw RobotCallTimeout("watchdog: " + std::string(method) +
                           " not called: " + state_->hung_method + " did not return within " +
                           Seconds(state_->hung_deadline_s) +
                           " earlier and the driver may still be inside it");
  const std::uint64_t seq = ++state_->submitted;
  state_->task = [slot, f = std::forward<F>(fn)]() mutable {
    try {
      if constexpr (std::is_void_v<T>) {
        f();
        slot->value = true;
      } else {
        slot->value.emplace(f());
      }
    } catch (...) {
      slot->error = std::current_exception();
    }
  };
  state_->work_cv.notify_one();
  if (!InterruptRequested()) interrupt_stopped_ = false;
  const auto deadline = Clock::now() + std::chrono::duration_cast<Clock::duration>(
                                           std::chrono::duration<double>(deadline_s));
  const auto finished = [&] { return state_->finished >= seq; };
  while (!finished()) {
    if (state_->done_cv.wait_until(lk, std::min(Clock::now() + kPollPeriod, deadline), finished))
      break;
    if (InterruptRequested() && !interrupt_stopped_) {
      // SIGINT / SIGTERM: the arm stops now; the call itself should then return soon.
      interrupt_stopped_ = true;
      lk.unlock();
      StopQuietly(inner_);
      lk.lock();
      continue;
    }
    if (Clock::now() >= deadline && !finished()) {
      state_->lost = true;
      state_->hung_method = method;
      state_->hung_deadline_s = deadline_s;
      state_->lost_reason = "watchdog: " + std::string(method) + " did not return within " +
                            Seconds(deadline_s) + "; stop() called";
      std::string why = state_->lost_reason;
      lk.unlock();
      StopQuietly(inner_);
      throw RobotCallTimeout(std::move(why));
    }
  }
  lk.unlock();
  if (slot->error) std::rethrow_exception(slot->error);
  if constexpr (!std::is_void_v<T>) return std::move(*slot->value);
}

template <class F>
MoveResult GuardedRobot::Motion(const char* method, double deadline_s, F&& fn) {
  try {
    return Call<MoveResult>(method, deadline_s, std::forward<F>(fn));
  } catch (const RobotCallTimeout& e) {  // a motion reports its timeout as a result
    return MoveResult::Timeout(e.what());
  }
}

// Episode control through the guard: the simulator's reset and judge run on the worker too.
class GuardedRobot::GuardedEpisodeControl final : public EpisodeControl {
 public:
  GuardedEpisodeControl(GuardedRobot& guard, EpisodeControl& inner)
      : guard_(guard), inner_(inner) {}
  void ResetEpisode(std::uint64_t seed) override {
    guard_.Call<void>("reset_episode", guard_.deadlines_.motion_s,
                      [&c = inner_, seed] { c.ResetEpisode(seed); });
  }
  TaskOutcome JudgeEpisode(bool settle, double settle_s) override {
    const double deadline = guard_.deadlines_.motion_s + (settle ? std::max(settle_s, 0.0) : 0.0);
    return guard_.Call<TaskOutcome>("judge_episode", deadline, [&c = inner_, settle, settle_s] {
      return c.JudgeEpisode(settle, settle_s);
    });
  }
  EpisodeControl* inner() const { return &inner_; }

 private:
  GuardedRobot& guard_;
  EpisodeControl& inner_;
};

void GuardedRobot::connect() {
  Call<void>("connect", deadlines_.motion_s, [&r = inner_] { r.connect(); });
}

void GuardedRobot::disconnect() {
  Call<void>("disconnect", deadlines_.motion_s, [&r = inner_] { r.disconnect(); });
}

RobotInfo GuardedRobot::info() {
  return Call<RobotInfo>("info", deadlines_.query_s, [&r = inner_] { return r.info(); });
}

EpisodeControl* GuardedRobot::episode_control() {
  EpisodeControl* c = Call<EpisodeControl*>("episode_control", deadlines_.query_s,
                                            [&r = inner_] { return r.episode_control(); });
  if (c == nullptr) return nullptr;
  if (!episode_control_ || episode_control_->inner() != c)
    episode_control_ = std::make_unique<GuardedEpisodeControl>(*this, *c);
  return episode_control_.get();
}

RgbdImage GuardedRobot::observe() {
  return Call<RgbdImage>("observe", deadlines_.observe_s, [&r = inner_] { return r.observe(); });
}

Pose4 GuardedRobot::ee_pose() {
  return Call<Pose4>("ee_pose", deadlines_.query_s, [&r = inner_] { return r.ee_pose(); });
}

MoveResult GuardedRobot::move_to(const Pose4& target_world) {
  return Motion("move_to", deadlines_.motion_s,
                [&r = inner_, target_world] { return r.move_to(target_world); });
}

MoveResult GuardedRobot::move_by(const Pose4& displacement_ee) {
  return Motion("move_by", deadlines_.motion_s,
                [&r = inner_, displacement_ee] { return r.move_by(displacement_ee); });
}

MoveResult GuardedRobot::apply_twist(const Twist& twist_ee, double dt) {
  const double deadline = (std::isfinite(dt) ? std::max(dt, 0.0) : 0.0) + deadlines_.twist_margin_s;
  return Motion("apply_twist", deadline,
                [&r = inner_, twist_ee, dt] { return r.apply_twist(twist_ee, dt); });
}

void GuardedRobot::set_gripper(double command) {
  Call<void>("set_gripper", deadlines_.query_s, [&r = inner_, command] { r.set_gripper(command); });
}

GripperState GuardedRobot::gripper_state() {
  return Call<GripperState>("gripper_state", deadlines_.query_s,
                            [&r = inner_] { return r.gripper_state(); });
}

void GuardedRobot::stop() { StopQuietly(inner_); }

double GuardedRobot::now() {
  return Call<double>("now", deadlines_.query_s, [&r = inner_] { return r.now(); });
}

bool GuardedRobot::lost() const {
  std::lock_guard lk(state_->m);
  return state_->lost;
}

std::string GuardedRobot::lost_reason() const {
  std::lock_guard lk(state_->m);
  return state_->lost_reason;
}

}  // namespace rarbot::runtime
