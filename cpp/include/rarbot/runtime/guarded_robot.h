// Driver calls under a deadline: a watchdog that holds even when a driver call never returns
// (a check after the call returns cannot). GuardedRobot runs every call of the wrapped driver on
// one persistent worker thread and waits for it with a deadline, polling the interrupt flag
// (SIGINT / SIGTERM) while it waits, so that a signal stops the arm now, not after the move.
#pragma once

#include <memory>
#include <mutex>
#include <string>
#include <thread>

#include "rarbot/robot.h"

namespace rarbot::runtime {

// How long each driver call may take (wall time, seconds) before the guard stops the arm.
struct CallDeadlines {
  double query_s = 2.0;         // ee_pose, now, info, set_gripper, episode_control
  double observe_s = 5.0;       // observe (a camera frame, perhaps over the network)
  double motion_s = 60.0;       // move_to, move_by; also connect, disconnect, episode control
  double twist_margin_s = 1.0;  // apply_twist may take its dt plus this margin
};

// Throws std::invalid_argument naming the field unless every deadline is finite and > 0.
void ValidateCallDeadlines(const CallDeadlines& deadlines);

// A Robot that forwards every call to `inner`, each on the same worker thread (drivers may be
// thread-affine: the thread that connected is the one that commands), under a deadline.
//  - Past its deadline a call is abandoned: inner.stop() is called from the waiting thread, the
//    guard is lost, and the call returns MoveResult::Timeout (motions) or throws
//    RobotCallTimeout (observe, ee_pose, now, info, set_gripper, connect, disconnect). Every
//    later call fails at once the same way, naming the method that hung: the driver's worker
//    is still inside it, and nothing else may be queued behind it.
//  - InterruptRequested() (SIGINT / SIGTERM) while a call runs: inner.stop() at once (once per
//    interrupt), then the guard keeps waiting for the call to return, until its deadline.
//  - stop() forwards directly from the calling thread (never through the worker, which may be
//    the one that hangs) and never throws. Drivers' stop() must be thread-safe (robot.h).
// Calls are serialised: one at a time, whichever thread makes them.
class GuardedRobot final : public Robot {
 public:
  explicit GuardedRobot(Robot& inner, CallDeadlines deadlines = {});
  // Joins the worker when it is idle. When a call hung, the worker is detached instead: it
  // holds its shared state itself (a shared_ptr), so when the call returns, if ever, it writes
  // only to that state and exits, never to this freed object. `inner` must then outlive the
  // hung call, as for any driver whose thread is still inside it.
  ~GuardedRobot() override;
  GuardedRobot(const GuardedRobot&) = delete;
  GuardedRobot& operator=(const GuardedRobot&) = delete;

  void connect() override;
  void disconnect() override;
  RobotInfo info() override;
  // The inner driver's episode control, its calls guarded too (deadline motion_s); nullptr if
  // the driver has none.
  EpisodeControl* episode_control() override;
  RgbdImage observe() override;
  Pose4 ee_pose() override;
  MoveResult move_to(const Pose4& target_world) override;
  MoveResult move_by(const Pose4& displacement_ee) override;
  MoveResult apply_twist(const Twist& twist_ee, double dt) override;
  void set_gripper(double command) override;
  GripperState gripper_state() override;
  void stop() override;
  double now() override;

  // A call overran its deadline: the driver is in an unknown state and is no longer called.
  bool lost() const;
  // "watchdog: move_by did not return within 60.000 s; stop() called", or "" unless lost().
  std::string lost_reason() const;
  // The worker's thread id: every forwarded call runs there.
  std::thread::id worker_id() const { return worker_id_; }
  const CallDeadlines& deadlines() const { return deadlines_; }

  struct State;  // shared with the worker (guarded_robot.cc)

 private:
  class GuardedEpisodeControl;
  template <class T, class F>
  T Call(const char* method, double deadline_s, F&& fn);
  template <class F>
  MoveResult Motion(const char* method, double deadline_s, F&& fn);

  Robot& inner_;
  CallDeadlines deadlines_;
  std::shared_ptr<State> state_;
  std::thread worker_;
  std::thread::id worker_id_;
  std::mutex call_mutex_;           // one call at a time
  bool interrupt_stopped_ = false;  // stop() already called for the current interrupt
  std::unique_ptr<GuardedEpisodeControl> episode_control_;
};

}  // namespace rarbot::runtime
