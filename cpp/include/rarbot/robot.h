// The robot interface: the contract every driver honours (the MuJoCo simulator, the gRPC bridge,
// a driver plugin, or a driver written in Python through the pybind11 trampoline).
#pragma once

#include <chrono>
#include <cstdint>
#include <limits>
#include <optional>
#include <stdexcept>
#include <string>
#include <string_view>
#include <vector>

#include "rarbot/geometry.h"
#include "rarbot/image.h"

namespace rarbot {

// Outcome of a motion command. `ok == false` carries a reason a person can act on
// (unreachable, outside the workspace, collision, timeout, stopped).
struct MoveResult {
  MoveResult() = default;
  MoveResult(bool ok_, std::string reason_, bool timed_out_ = false)
      : ok(ok_), reason(std::move(reason_)), timed_out(timed_out_) {}

  bool ok = true;
  std::string reason;
  // The call did not return within its deadline (a remote call past its deadline, or the
  // runtime's call guard): the runtime ends the episode as a watchdog stop, not a refusal.
  bool timed_out = false;
  // What the driver actually commanded after its own clipping, when it says: the world target
  // of move_to / move_by, the end-effector twist of apply_twist. Stored in the episode record
  // beside what the runtime asked for.
  std::optional<Pose4> executed_pose;
  std::optional<Twist> executed_twist;
  static MoveResult Ok() { return {}; }
  static MoveResult Fail(std::string why) { return {false, std::move(why)}; }
  static MoveResult Timeout(std::string why) { return {false, std::move(why), true}; }
};

// A query (observe, ee_pose, now, info, set_gripper, gripper_state) that did not return within its
// deadline: thrown by the runtime's call guard (runtime/guarded_robot.h); the runtime ends the
// episode as a watchdog stop.
class RobotCallTimeout : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

// The wrist camera's pinhole model at the size the driver delivers images, and where its
// optical centre sits in the end-effector's yaw frame (metres). Optional: retrieval, alignment
// and replay need no calibration; only the registration refinement uses it.
struct CameraModel {
  int height = 0, width = 0;
  double fx = 0, fy = 0, cx = 0, cy = 0;  // pixels
  double offset_x_m = 0, offset_y_m = 0;  // optical centre in the yaw frame (hand-eye offset)
  // Vertical field of view (degrees) of this model.
  double FovyDeg() const;
  // A model of a camera with square pixels and the principal point at the centre.
  static CameraModel FromFovy(int height, int width, double fovy_deg, double offset_x_m = 0,
                              double offset_y_m = 0);
};

// Throws std::invalid_argument naming `source` and the field unless sizes and focal lengths are
// positive and every value finite.
void ValidateCameraModel(const CameraModel& camera, std::string_view source);

// A driver's self-description (LeRobot's robots describe what they observe and accept alike).
struct RobotInfo {
  std::string driver = "unknown";         // e.g. "sim", "ur_rtde", "franka"
  int image_height = 0, image_width = 0;  // size of observe()'s images; 0: not stated
  std::optional<CameraModel> camera;      // absent: the driver knows nothing about its lens
  // Depth in RgbdImage is always float metres; a driver states the unit its sensor reports in
  // (e.g. 0.001 for a RealSense's z16 millimetres) for the record.
  double depth_unit_m = 1.0;
  // The box the end-effector may be commanded in (world frame, metres), when the driver has one.
  std::optional<Vec3> workspace_min, workspace_max;
  double max_linear_speed = 0;            // m/s the driver itself enforces (0: not stated)
  double max_angular_speed = 0;           // rad/s
  double max_linear_accel = 0;            // m/s^2
  std::vector<std::string> capabilities;  // e.g. "gripper", "teach_mode", "episode_control"
  // rad: the largest yaw turn, either way, from a taught pose that the driver reaches (0: not
  // stated, any yaw). rarbot's yaw is free over the circle, an arm's last joint often is not (a
  // Franka's spans +-2.9 rad): collection draws its poses within this of the bottleneck's yaw
  // (LimitToRobot, rarbot/collection_poses.h) instead of having them refused and skipped. A
  // driver whose reach depends on the taught pose (a Franka's on its last joint there) states
  // the best case; what it still refuses, collection skips.
  double max_yaw_turn = 0;
  bool Has(std::string_view capability) const;
};

// How a simulated task ended: the simulator's own physical predicate.
struct TaskOutcome {
  bool success = false;
  double progress = 0;
  std::string detail;  // e.g. "lift 0.112 m, held 1.40 s"
  std::string object, split, task;
};

// Episode control that only a simulator offers: a scene reset to a seeded placement and the
// task's verdict, so that a remote or plugged-in simulator is benchmarked with the same success
// predicate as the one in process.
class EpisodeControl {
 public:
  virtual ~EpisodeControl() = default;
  // New episode: the scene placed from `seed`, the arm at its start pose.
  virtual void ResetEpisode(std::uint64_t seed) = 0;
  // Runs `settle_s` of physics when `settle` (a grasp must hold), then judges the task.
  virtual TaskOutcome JudgeEpisode(bool settle, double settle_s) = 0;
};

// One reading of an arm in teach mode: where the person's hand has put the end-effector (the
// full SE(3) pose, a demonstration may tilt the hand), the gripper command, the robot's clock
// and the driver's confirm button (a pilot or wrist button), when it has one.
struct TeachSample {
  SE3 pose_world = SE3::Identity();  // T_WE, world frame
  double gripper = 0;                // command in [0, 1]
  double robot_time_s = 0;
  bool button = false;  // pressed at this reading
};

// Teach mode (capability "teach_mode"): the arm yields to a person's hand (a real arm's
// gravity-compensated guiding mode; the simulator's scripted hand) and reports where it is.
// While it is on, motion commands are refused: the person moves the arm, not the program.
class TeachControl {
 public:
  virtual ~TeachControl() = default;
  virtual void SetTeachMode(bool on) = 0;
  virtual bool TeachMode() = 0;
  virtual TeachSample ReadTeach() = 0;
};

// "ok" or "failed: <reason>", for logs and the Python repr.
std::string ToString(const MoveResult& result);

// Ok when every field of `pose` is finite; otherwise a failure naming `what` (e.g.
// "move_to target") and the offending pose. Drivers call it before commanding motion.
MoveResult ValidatePose4(const Pose4& pose, std::string_view what);

// What the gripper holds, as the driver senses it (Franka: the Hand's width with the fingers
// commanded closed; Robotiq: the object-detection status; the simulator: fingers commanded
// closed and stopped apart by something). Retrieval uses it to pick among demonstrations that start
// in the same state (a pour starts holding a cup, a grasp with empty fingers), which the wrist
// image cannot show when the held object is out of view. `known` false: the driver cannot tell.
struct GripperState {
  bool known = false;
  bool holding = false;  // closed on an object
  // Distance between the fingers (m); NaN when the driver does not measure it.
  double width_m = std::numeric_limits<double>::quiet_NaN();
};

// Throws std::invalid_argument naming `source` unless `image` is non-empty, its buffers hold
// height * width * 3 RGB bytes and height * width depths, and every depth is finite and >= 0.
void CheckObservation(const RgbdImage& image, std::string_view source);

class Robot {
 public:
  virtual ~Robot() = default;

  // Life cycle (LeRobot's connect / disconnect): no-ops for a driver that is ready when built.
  virtual void connect() {}
  virtual void disconnect() {}
  // What the driver observes and accepts; the default states nothing.
  virtual RobotInfo info() { return {}; }
  // A simulator's episode control, or nullptr (every real arm). Owned by the robot.
  virtual EpisodeControl* episode_control() { return nullptr; }
  // Teach mode for kinesthetic teaching, or nullptr. Owned by the robot.
  virtual TeachControl* teach_control() { return nullptr; }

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
  // What the gripper holds now; the default: unknown (retrieval is then not filtered by it).
  virtual GripperState gripper_state() { return {}; }
  // Stops all motion now (safety path; must never throw). Must be thread-safe: the runtime's
  // call guard calls it from the waiting thread while another call (a hung move_to, a blocking
  // move_by interrupted by SIGINT / SIGTERM) is still running on the driver's worker thread.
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
