// The robot interface: the contract every driver honours (the MuJoCo simulator now, a real
// arm driver later, or a driver written in Python through the pybind11 trampoline).
#pragma once

#include <chrono>
#include <string>
#include <string_view>

#include "rarbot/geometry.h"
#include "rarbot/image.h"

namespace rarbot {

// Outcome of a motion command. `ok == false` carries a reason a person can act on
// (unreachable, outside the workspace, collision, timeout, stopped).
struct MoveResult {
  bool ok = true;
  std::string reason;
  static MoveResult Ok() { return {}; }
  static MoveResult Fail(std::string why) { return {false, std::move(why)}; }
};

// "ok" or "failed: <reason>", for logs and the Python repr.
std::string ToString(const MoveResult& result);

// Ok when every field of `pose` is finite; otherwise a failure naming `what` (e.g.
// "move_to target") and the offending pose. Drivers call it before commanding motion.
MoveResult ValidatePose4(const Pose4& pose, std::string_view what);

// Throws std::invalid_argument naming `source` unless `image` is non-empty, its buffers hold
// height * width * 3 RGB bytes and height * width depths, and every depth is finite and >= 0.
void CheckObservation(const RgbdImage& image, std::string_view source);

class Robot {
 public:
  virtual ~Robot() = default;

  // Wrist RGB-D observation from the camera rigidly fixed to the end-effector.
  virtual RgbdImage observe() = 0;
  // Current 4-DoF end-effector pose in the world frame (what forward kinematics gives).
  virtual Pose4 ee_pose() = 0;
  // Blocking, position-controlled, speed-limited motion to a world 4-DoF pose.
  virtual MoveResult move_to(const Pose4& target_world) = 0;
  // Blocking motion by a 4-DoF displacement expressed in the end-effector yaw frame.
  virtual MoveResult move_by(const Pose4& displacement_ee) {
    return move_to(ApplyDisplacement(ee_pose(), displacement_ee));
  }
  // Streamed velocity control: applies an end-effector-frame twist for dt seconds.
  virtual MoveResult apply_twist(const Twist& twist_ee, double dt) = 0;
  // Gripper command in [0, 1]: 0 fully open, 1 fully closed.
  virtual void set_gripper(double command) = 0;
  // Stops all motion now (safety path; must never throw).
  virtual void stop() = 0;
  // The robot's clock in seconds (monotonic, arbitrary origin): what the runtime's watchdog and
  // alignment time limit measure. A real arm runs in wall time (the default, steady_clock); a
  // simulator returns its simulated time, so a simulation slower than real time is not mistaken
  // for a stalled control loop.
  virtual double now() {
    return std::chrono::duration<double>(std::chrono::steady_clock::now().time_since_epoch())
        .count();
  }
};

}  // namespace rarbot
