#include "rarbot/runtime/replay.h"

#include <algorithm>
#include <cmath>
#include <string>

namespace rarbot::runtime {

Status Replay(Robot& robot, const DemoTrajectory& traj, const SafetyLimits& limits,
              EpisodeRecord& record) {
  record.replay_steps = 0;
  record.replay_clipped_steps = 0;
  record.replay_max_clip = 0.0;
  if (traj.twist.empty())
    return Status::Fail(Outcome::kEmptyTrajectory,
                        "the retrieved demonstration has no trajectory steps");
  Twist previous;  // the arm is at rest after alignment
  double gripper = std::nan("");
  try {
    for (std::size_t t = 0; t < traj.twist.size(); ++t) {
      // The step suffix is only built on failure (no allocation on the steady-state path).
      auto at = [t](Status s) {
        s.detail += " (replay step " + std::to_string(t) + ")";
        return s;
      };
      if (InterruptRequested())
        return at(Status::Fail(Outcome::kInterrupted, "interrupted during replay"));
      const Twist& twist = traj.twist[t];
      if (Status s = CheckFinite(twist, "demonstration twist"); !s.ok()) return at(s);
      if (Status s = CheckTwist(limits, twist, previous, traj.dt); !s.ok()) return at(s);
      const Pose4 here = robot.ee_pose();
      if (!AllFinite(here))
        return at(Status::Fail(Outcome::kRobotFailure, "robot ee_pose is not finite"));
      const Vec3 next = IntegrateTwist(EndEffectorToSE3(here), twist, traj.dt).translation();
      if (Status s = CheckWorkspace(limits, next, "replay target"); !s.ok()) return at(s);
      // The watchdog measures the control step on the robot's clock (simulated time in sim).
      double t0 = 0.0, t1 = 0.0;
      if (Status s = ReadRobotClock(robot, t0); !s.ok()) return at(s);
      if (traj.gripper[t] != gripper) {
        gripper = traj.gripper[t];
        robot.set_gripper(gripper);
      }
      const MoveResult r = robot.apply_twist(twist, traj.dt);
      if (r.timed_out)
        return at(Status::Fail(Outcome::kWatchdog, "apply_twist timed out: " + r.reason));
      if (!r.ok) return at(Status::Fail(Outcome::kRobotFailure, "apply_twist failed: " + r.reason));
      ++record.replay_steps;
      if (r.executed_twist) {
        const double clip = (r.executed_twist->ToVector() - twist.ToVector()).cwiseAbs().maxCoeff();
        if (clip > 1e-9) ++record.replay_clipped_steps;
        record.replay_max_clip = std::max(record.replay_max_clip, clip);
      }
      if (Status s = ReadRobotClock(robot, t1); !s.ok()) return at(s);
      if (Status s = CheckWatchdog(limits, t1 - t0, "replay step"); !s.ok()) return at(s);
      previous = twist;
    }
  } catch (const RobotCallTimeout& e) {  // ee_pose or set_gripper past its deadline
    return Status::Fail(Outcome::kWatchdog,
                        std::string("robot call timed out during replay: ") + e.what());
  } catch (const std::exception& e) {
    return Status::Fail(Outcome::kRobotFailure,
                        std::string("robot threw during replay: ") + e.what());
  }
  return Status::Ok();
}

}  // namespace rarbot::runtime
