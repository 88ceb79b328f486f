// SimRobot: Robot commands as mocap-target motion plus physics stepping.
#include "rarbot/sim/sim_robot.h"

#include <algorithm>
#include <cmath>
#include <sstream>
#include <stdexcept>

namespace rarbot::sim {
namespace {

double RotationAngle(const Eigen::Matrix3d& a, const Eigen::Matrix3d& b) {
  return Eigen::AngleAxisd(a.transpose() * b).angle();
}

std::string Mm(double metres) {
  std::ostringstream s;
  s.precision(1);
  s << std::fixed << metres * 1000.0 << " mm";
  return s.str();
}

}  // namespace

SimRobot::SimRobot(std::shared_ptr<World> world, std::shared_ptr<Renderer> renderer,
                   SimRobotConfig config)
    : world_(std::move(world)), renderer_(std::move(renderer)), config_(config) {
  if (!world_) throw std::invalid_argument("sim::SimRobot: world is null");
  if (config_.max_linear_speed <= 0 || config_.max_angular_speed <= 0)
    throw std::invalid_argument(
        "sim::SimRobot: max_linear_speed and max_angular_speed must be > 0");
}

SimRobot::SimRobot(std::shared_ptr<World> world, SimRobotConfig config)
    : SimRobot(world, world ? std::make_shared<Renderer>(*world) : nullptr, config) {}

RgbdImage SimRobot::observe() {
  if (!renderer_) throw std::logic_error("sim::SimRobot: no renderer");
  std::lock_guard lock(mutex_);
  return renderer_->RenderWrist(*world_);
}

Pose4 SimRobot::ee_pose() {
  std::lock_guard lock(mutex_);
  return world_->EePose();
}

namespace {
MoveResult TeachModeRefusal(const char* command) {
  return MoveResult::Fail(std::string(command) +
                          ": teach mode is on (the arm follows the hand); turn it off first");
}
}  // namespace

void SimRobot::SetTeachMode(bool on) {
  std::lock_guard lock(mutex_);
  if (on && !teach_mode_.load()) Hold();  // the hand takes over from where the arm is
  teach_mode_.store(on);
}

TeachSample SimRobot::ReadTeach() {
  std::lock_guard lock(mutex_);
  world_->Kinematics();
  TeachSample t;
  t.pose_world = world_->GripperPose();
  t.gripper = world_->GripperCommand();
  t.robot_time_s = world_->time();
  return t;
}

MoveResult SimRobot::HandStep(const SE3& target, double gripper, double dt) {
  std::lock_guard lock(mutex_);
  if (!teach_mode_.load())
    return MoveResult::Fail("SimRobot::HandStep: teach mode is off (the hand is ignored)");
  if (!target.matrix().allFinite() || !std::isfinite(gripper) || !(dt > 0))
    return MoveResult::Fail("SimRobot::HandStep: expected a finite pose and gripper, dt > 0");
  if (!InWorkspace(target.translation()))
    return MoveResult::Fail("SimRobot::HandStep: the hand left the workspace");
  world_->SetGripperCommand(gripper);
  const SE3 start = world_->MocapPose();
  const Eigen::Quaterniond q0(start.linear()), q1(target.linear());
  const int steps = std::max(1, static_cast<int>(std::lround(dt / world_->dt())));
  for (int i = 1; i <= steps; ++i) {
    const double a = static_cast<double>(i) / steps;
    SE3 T = SE3::Identity();
    T.linear() = q0.slerp(a, q1).toRotationMatrix();
    T.translation() = (1 - a) * start.translation() + a * target.translation();
    world_->SetMocapPose(T);
    Step();
  }
  Monitor();
  return MoveResult::Ok();
}

bool SimRobot::InWorkspace(const Vec3& p) const {
  return world_->Workspace(config_.workspace_margin).contains(p);
}

void SimRobot::SetStepCallback(std::function<void()> callback, int period_steps) {
  if (period_steps < 1)
    throw std::invalid_argument("SimRobot::SetStepCallback: period_steps must be >= 1");
  step_callback_ = std::move(callback);
  callback_period_ = period_steps;
}

void SimRobot::Step() {
  world_->Step();
  if (step_callback_ && ++steps_ % callback_period_ == 0) step_callback_();
}

void SimRobot::Wait(double seconds) {
  const int n = static_cast<int>(std::lround(seconds / world_->dt()));
  for (int i = 0; i < n; ++i) Step();
}

void SimRobot::Hold() { world_->SetMocapPose(world_->GripperPose()); }

MoveResult SimRobot::move_to(const Pose4& target_world) {
  if (teach_mode_.load()) return TeachModeRefusal("move_to");
  if (MoveResult valid = ValidatePose4(target_world, "SimRobot::move_to target"); !valid.ok)
    return valid;
  MoveResult r = MoveToSE3(EndEffectorToSE3(target_world));
  Monitor();
  return r;
}

void SimRobot::Monitor() {
  if (monitor_) monitor_->Update(*world_);
}

RobotInfo SimRobot::info() {
  RobotInfo info;
  info.driver = "sim";
  const WorldConfig& wc = world_->config();
  info.image_height = wc.wrist_camera.height;
  info.image_width = wc.wrist_camera.width;
  // The camera's optical centre in the yaw frame (the end-effector at the origin, yaw 0), as the
  // wrist_camera_in_yaw_frame attribute of collection records it.
  const Vec3 in_yaw = WristCameraPosition({0, 0, 0, 0}, wc);
  info.camera = CameraModel::FromFovy(wc.wrist_camera.height, wc.wrist_camera.width,
                                      wc.wrist_camera.fovy_deg, in_yaw.x(), in_yaw.y());
  const auto box = world_->Workspace(config_.workspace_margin);
  info.workspace_min = box.min();
  info.workspace_max = box.max();
  info.max_linear_speed = config_.max_linear_speed;
  info.max_angular_speed = config_.max_angular_speed;
  info.capabilities = {"gripper", "gripper_state", "episode_control", "teach_mode"};
  return info;
}

void SimRobot::ResetEpisode(std::uint64_t seed) {
  world_->Reset(seed);
  monitor_ = std::make_unique<TaskMonitor>(*world_);
}

TaskOutcome SimRobot::JudgeEpisode(bool settle, double settle_s) {
  if (!monitor_)
    throw std::logic_error("sim::SimRobot::JudgeEpisode: no episode (call ResetEpisode first)");
  if (settle) {
    // Physics in 50 ms slices, the monitor updated after each: a grasp must hold its time.
    const int per_update = std::max(1, static_cast<int>(0.05 / world_->dt()));
    for (double t = 0; t < settle_s; t += per_update * world_->dt()) {
      Wait(per_update * world_->dt());
      monitor_->Update(*world_);
    }
  }
  monitor_->Update(*world_);
  const TaskStatus status = monitor_->Status();
  const ObjectSpec& spec = world_->object();
  return {status.success, status.progress, status.detail, spec.name, spec.split, spec.task};
}

MoveResult SimRobot::MoveToSE3(const SE3& target) {
  if (teach_mode_.load()) return TeachModeRefusal("move_to");
  const unsigned generation = stop_generation_.load();
  const double t0 = world_->time();
  const Vec3 p = target.translation();
  if (!target.matrix().allFinite())
    return MoveResult::Fail("SimRobot::MoveToSE3: target pose is not finite");
  if (!InWorkspace(p)) {
    const auto box = world_->Workspace(config_.workspace_margin);
    std::ostringstream s;
    s << "target (" << p.x() << ", " << p.y() << ", " << p.z()
      << ") is outside the workspace box x [" << box.min().x() << ", " << box.max().x() << "], y ["
      << box.min().y() << ", " << box.max().y() << "], z [" << box.min().z() << ", "
      << box.max().z() << "] (m)";
    last_motion_time_ = 0;
    return MoveResult::Fail(s.str());
  }
  // Straight line (translation) and slerp (rotation) from where the gripper is, at the speed
  // limits; the mocap target leads, the welded gripper follows.
  const SE3 start = world_->GripperPose();
  const Eigen::Quaterniond q0(start.linear()), q1(target.linear());
  const double distance = (p - start.translation()).norm();
  const double angle = RotationAngle(start.linear(), target.linear());
  const double duration =
      std::max(distance / config_.max_linear_speed, angle / config_.max_angular_speed);
  const int steps = std::max(1, static_cast<int>(std::ceil(duration / world_->dt())));
  for (int i = 1; i <= steps; ++i) {
    if (stop_generation_.load() != generation) {
      Hold();
      last_motion_time_ = world_->time() - t0;
      return MoveResult::Fail("stopped");
    }
    const double a = static_cast<double>(i) / steps;
    SE3 T = SE3::Identity();
    T.linear() = q0.slerp(a, q1).toRotationMatrix();
    T.translation() = (1 - a) * start.translation() + a * p;
    world_->SetMocapPose(T);
    Step();
  }
  world_->SetMocapPose(target);
  MoveResult r = WaitSettled(target, config_.settle_timeout, generation);
  last_motion_time_ = world_->time() - t0;
  return r;
}

MoveResult SimRobot::WaitSettled(const SE3& target, double timeout, unsigned generation) {
  const int max_steps = static_cast<int>(std::ceil(timeout / world_->dt()));
  double pos_err = 0, rot_err = 0;
  for (int i = 0; i <= max_steps; ++i) {
    world_->Kinematics();
    const SE3 T = world_->GripperPose();
    pos_err = (T.translation() - target.translation()).norm();
    rot_err = RotationAngle(T.linear(), target.linear());
    const double speed = world_->BodyLinearVelocity(kGripperBody).norm();
    if (pos_err <= config_.position_tolerance && rot_err <= config_.angle_tolerance &&
        speed <= config_.settle_speed)
      return MoveResult::Ok();
    if (i == max_steps) break;
    if (stop_generation_.load() != generation) {
      Hold();
      return MoveResult::Fail("stopped");
    }
    Step();
  }
  std::ostringstream s;
  s.precision(3);
  s << "target not reached within " << timeout << " s of settling: position error " << Mm(pos_err)
    << " (tolerance " << Mm(config_.position_tolerance) << "), rotation error " << rot_err
    << " rad (tolerance " << config_.angle_tolerance << "); blocked by a collision?";
  return MoveResult::Fail(s.str());
}

MoveResult SimRobot::apply_twist(const Twist& twist_ee, double dt) {
  if (teach_mode_.load()) return TeachModeRefusal("apply_twist");
  MoveResult r = StepTwist(twist_ee, dt);
  Monitor();
  return r;
}

MoveResult SimRobot::StepTwist(const Twist& twist_ee, double dt) {
  if (!twist_ee.ToVector().allFinite()) return MoveResult::Fail("apply_twist: twist is not finite");
  if (!(dt >= 0))
    return MoveResult::Fail("apply_twist: dt must be >= 0, got " + std::to_string(dt));
  const unsigned generation = stop_generation_.load();
  const double t0 = world_->time();
  const int steps = std::max(1, static_cast<int>(std::lround(dt / world_->dt())));
  const double h = dt / steps;
  // Integrate the commanded (mocap) pose, not the measured one: open-loop replay of a
  // demonstration then follows T(t) = T(0) exp(t xi) exactly, without weld-lag drift.
  SE3 T = world_->MocapPose();
  for (int i = 0; i < steps; ++i) {
    if (stop_generation_.load() != generation) {
      Hold();
      last_motion_time_ = world_->time() - t0;
      return MoveResult::Fail("stopped");
    }
    const SE3 next = IntegrateTwist(T, twist_ee, h);
    if (!InWorkspace(next.translation())) {
      last_motion_time_ = world_->time() - t0;
      const Vec3 p = next.translation();
      std::ostringstream s;
      s << "apply_twist: the end-effector would leave the workspace at (" << p.x() << ", " << p.y()
        << ", " << p.z() << ") m; motion stopped there";
      return MoveResult::Fail(s.str());
    }
    T = next;
    world_->SetMocapPose(T);
    Step();
  }
  last_motion_time_ = world_->time() - t0;
  return MoveResult::Ok();
}

void SimRobot::set_gripper(double command) {
  const double before = world_->GripperCommand();
  world_->SetGripperCommand(command);
  if (config_.gripper_timeout <= 0 || std::abs(world_->GripperCommand() - before) < 1e-9) return;
  const unsigned generation = stop_generation_.load();
  const int max_steps = static_cast<int>(std::ceil(config_.gripper_timeout / world_->dt()));
  int still = 0;
  for (int i = 0; i < max_steps && still < 10; ++i) {
    if (stop_generation_.load() != generation) return;
    Step();
    still = (i > 20 && world_->FingerSpeed() < config_.gripper_settle_speed) ? still + 1 : 0;
  }
}

GripperState SimRobot::gripper_state() {
  std::lock_guard lock(mutex_);
  GripperState g;
  g.known = true;
  g.width_m = std::max(0.0, world_->GripperOpening());  // pads pressed together read < 0
  // Closed empty, the pads meet (opening ~0); anything held keeps them apart.
  g.holding = world_->GripperCommand() >= 0.5 && g.width_m > kHoldingMinWidthM;
  return g;
}

void SimRobot::stop() { stop_generation_.fetch_add(1); }

double SimRobot::now() { return world_->time(); }

}  // namespace rarbot::sim
