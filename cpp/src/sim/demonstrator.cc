#include "rarbot/sim/demonstrator.h"

#include <algorithm>
#include <cmath>
#include <numbers>
#include <stdexcept>

namespace rarbot::sim {
namespace {

constexpr double kFingerLength = 0.05;

double P(const World& w, const char* key) {
  const auto& p = w.object().params;
  const auto it = p.find(key);
  if (it == p.end())
    throw std::invalid_argument("demonstrator: object '" + w.object().name + "' has no param \"" +
                                key + "\"");
  return it->second;
}

// Object-frame 4-DoF end-effector pose -> world SE(3) end-effector pose.
SE3 InWorld(const World& w, double x, double y, double z, double yaw) {
  const Pose4 o = w.ObjectPose4();
  const double c = std::cos(o.theta), s = std::sin(o.theta);
  return EndEffectorToSE3(
      {o.x + c * x - s * y, o.y + s * x + c * y, o.z + z, WrapAngle(o.theta + yaw)});
}

}  // namespace

Pose4 BottleneckInWorld(const World& w) {
  const Pose4& b = w.object().bottleneck_in_object;
  return EndEffectorFromSE3(InWorld(w, b.x, b.y, b.z, b.theta));
}

std::vector<Waypoint> ExpertPlan(const World& w, const ExpertPerturbation& pert) {
  const std::string& task = w.object().task;
  const Vec3 d = pert.offset;
  const double k = pert.motion_scale;
  const double gx = P(w, "grasp_x") + d.x(), gy = P(w, "grasp_y") + d.y(),
               gz = P(w, "grasp_z") + d.z();
  const double yaw = P(w, "grasp_yaw");
  std::vector<Waypoint> plan;
  if (task == "grasp") {
    const SE3 above = InWorld(w, gx, gy, gz + kFingerLength + 0.04, yaw);
    const SE3 grasp = InWorld(w, gx, gy, gz + kFingerLength, yaw);
    const SE3 lifted =
        InWorld(w, gx, gy, gz + kFingerLength + k * (P(w, "lift_height") + 0.04), yaw);
    plan = {{above, 0, 1.2},
            {grasp, 0, 0.8},
            {grasp, 1, 0.6},
            {lifted, 1, 1.5},
            {lifted, 1, P(w, "hold_time") + 0.4}};
  } else if (task == "pour") {
    // Cup above the container, tilted about the finger-closing axis (x_E) so the particles
    // leave its rim over the container centre.
    const double rim = P(w, "rim_z");
    // The upright cup's bottom hangs 8.5 cm below E: approach with it 1.5 cm above the rim.
    const SE3 over = InWorld(w, gx, gy, rim + 0.10, 0);
    const double tilt = k * 2.2;  // ~126 degrees
    SE3 tilted = over * ExpSE3((Vec6() << 0, 0, 0, tilt, 0, 0).finished());
    // Shift so that the cup's opening (2.5 cm along the cup axis from E, +z_E) is over the centre.
    const Vec3 opening = tilted * Vec3(0, 0, 0.025);
    tilted.translation() +=
        Vec3(over.translation().x() - opening.x(), over.translation().y() - opening.y(), 0);
    SE3 over_shifted = over;
    over_shifted.translation() = tilted.translation();
    // Leave upwards while still tilted, then turn the empty cup back upright.
    SE3 away = tilted;
    away.translation().z() += 0.12;
    SE3 upright = over_shifted;
    upright.translation().z() += 0.12;
    plan = {{over, 1, 1.5},   {over_shifted, 1, 0.5}, {tilted, 1, 3.0},
            {tilted, 1, 1.0}, {away, 1, 1.0},         {upright, 1, 1.0}};
  } else if (task == "close_bottle") {
    // Cap lower edge at the seated height, pressed 2 mm, released, gripper backs off.
    const double seated = P(w, "neck_top_z") - P(w, "cap_inner_depth");
    const double e = 0.053;  // E origin above the cap's lower edge (held_in_gripper)
    const SE3 above = InWorld(w, gx, gy, P(w, "neck_top_z") + 0.01 + e, yaw);
    const SE3 seat = InWorld(w, gx, gy, seated - 0.002 + e, yaw);
    const SE3 up = InWorld(w, gx, gy, seated + e + 0.06, yaw);
    plan = {{above, 1, 1.2}, {seat, 1, 1.0}, {seat, 0, 0.6}, {up, 0, 1.0}};
  } else if (task == "insert_bread") {
    const double top = P(w, "top_z"), sh = P(w, "slice_height");
    const double e = 0.025 + sh;  // E origin above the slice's bottom
    const SE3 above = InWorld(w, gx, gy, top + 0.02 + e, yaw);
    const SE3 in = InWorld(w, gx, gy, top - k * (P(w, "insert_depth") + 0.012) + e, yaw);
    const SE3 up = InWorld(w, gx, gy, top + 0.12 + e, yaw);
    plan = {{above, 1, 1.0}, {in, 1, 1.5}, {in, 0, 0.6}, {up, 0, 1.0}};
  } else if (task == "unscrew") {
    const SE3 above = InWorld(w, gx, gy, gz + kFingerLength + 0.03, yaw);
    const SE3 grasp = InWorld(w, gx, gy, gz + kFingerLength, yaw);
    // Counter-clockwise seen from above = rotation about -z_E (z_E points down).
    const double turn = k * (P(w, "unscrew_angle") + 1.5);  // the grip slips ~20%
    // Two half turns: each segment's rotation stays below pi, where LogSE3 is unambiguous.
    const SE3 half = grasp * ExpSE3((Vec6() << 0, 0, 0, 0, 0, -turn / 2).finished());
    const SE3 turned = grasp * ExpSE3((Vec6() << 0, 0, 0, 0, 0, -turn).finished());
    const SE3 up = turned * ExpSE3((Vec6() << 0, 0, -0.05, 0, 0, 0).finished());
    plan = {{above, 0, 1.0},  {grasp, 0, 0.6},  {grasp, 1, 0.6}, {half, 1, 1.5},
            {turned, 1, 1.5}, {turned, 0, 0.5}, {up, 0, 0.8}};
  } else {
    throw std::invalid_argument("demonstrator: unknown task '" + task + "' of object '" +
                                w.object().name + "'");
  }
  return plan;
}

Trajectory PlanToTrajectory(const SE3& start, const std::vector<Waypoint>& plan, double dt) {
  Trajectory t;
  t.dt = dt;
  SE3 from = start;
  for (const Waypoint& wp : plan) {
    const int n = std::max(1, static_cast<int>(std::lround(wp.duration / dt)));
    const Vec6 xi = LogSE3(from.inverse() * wp.pose) / (n * dt);
    for (int i = 0; i < n; ++i) {
      t.twist.push_back(Twist::FromVector(xi));
      t.gripper.push_back(wp.gripper);
    }
    from = wp.pose;
  }
  return t;
}

HandPath ScriptedHand(const World& world, const SE3& start, const std::string& phase, double dt) {
  if (!(dt > 0)) throw std::invalid_argument("ScriptedHand: dt must be > 0");
  HandPath hand;
  hand.dt = dt;
  if (phase == "bottleneck") {
    // A person's unhurried reach, 10 cm/s and 0.5 rad/s (at least a second), along the straight
    // line with the turn spread over it, as move_to goes: a screw motion would swing an object
    // the hand holds in an arc through the scene (it knocked the pour scenes' container), then
    // half a second still at b^W, where the person confirms.
    const SE3 b = EndEffectorToSE3(BottleneckInWorld(world));
    const Eigen::Quaterniond q0(start.linear()), q1(b.linear());
    const double seconds =
        std::max({1.0, (b.translation() - start.translation()).norm() / 0.10,
                  Eigen::AngleAxisd(start.linear().transpose() * b.linear()).angle() / 0.5});
    const int moving = std::max(1, static_cast<int>(std::lround(seconds / dt)));
    const int still = static_cast<int>(std::lround(0.5 / dt));
    for (int i = 1; i <= moving + still; ++i) {
      const double a = std::min(1.0, static_cast<double>(i) / moving);
      SE3 T = SE3::Identity();
      T.linear() = q0.slerp(a, q1).toRotationMatrix();
      T.translation() = (1 - a) * start.translation() + a * b.translation();
      hand.pose.push_back(T);
      hand.gripper.push_back(0.0);
    }
    return hand;
  }
  if (phase != "demonstrate")
    throw std::invalid_argument(
        "ScriptedHand: phase: expected \"bottleneck\" or \"demonstrate\", got \"" + phase + "\"");
  const Trajectory t = PlanToTrajectory(start, ExpertPlan(world), dt);
  SE3 T = start;
  for (std::size_t i = 0; i < t.size(); ++i) {
    T = IntegrateTwist(T, t.twist[i], dt);
    hand.pose.push_back(T);
    hand.gripper.push_back(t.gripper[i]);
  }
  return hand;
}

Trajectory ApproachTrajectory(const SE3& start, const SE3& goal, double gripper, double dt,
                              const ApproachProfile& profile) {
  if (!(dt > 0) || !(profile.peak_linear > 0) || !(profile.peak_angular > 0))
    throw std::invalid_argument("ApproachTrajectory: dt, peak_linear and peak_angular must be > 0");
  // s(u) = (1 - cos(pi u)) / 2 peaks at ds/dt = pi / (2 T): T from the peak speeds.
  const double distance = (goal.translation() - start.translation()).norm();
  const double angle = Eigen::AngleAxisd(start.linear().transpose() * goal.linear()).angle();
  const double seconds =
      std::max({profile.min_seconds, std::numbers::pi / 2 * distance / profile.peak_linear,
                std::numbers::pi / 2 * angle / profile.peak_angular});
  const int n = std::max(1, static_cast<int>(std::ceil(seconds / dt)));
  const Eigen::Quaterniond q0(start.linear()), q1(goal.linear());
  auto at = [&](int i) {
    const double s = i >= n ? 1.0 : 0.5 * (1 - std::cos(std::numbers::pi * i / n));
    SE3 T = SE3::Identity();
    T.linear() = q0.slerp(s, q1).toRotationMatrix();
    T.translation() = (1 - s) * start.translation() + s * goal.translation();
    return T;
  };
  Trajectory t;
  t.dt = dt;
  SE3 from = start;
  for (int i = 1; i <= n; ++i) {
    const SE3 to = i == n ? goal : at(i);
    // Body-frame twist between successive poses, as PlanToTrajectory derives its steps.
    t.twist.push_back(Twist::FromVector(LogSE3(from.inverse() * to) / dt));
    t.gripper.push_back(gripper);
    from = to;
  }
  return t;
}

RecordedApproach RecordApproach(SimRobot& robot, bool record_frames, double dt,
                                const ApproachProfile& profile) {
  World& w = robot.world();
  RecordedApproach a;
  const Pose4 b = BottleneckInWorld(w);
  const SE3 goal = EndEffectorToSE3(b);
  a.trajectory = ApproachTrajectory(w.MocapPose(), goal, w.GripperCommand(), dt, profile);
  a.motion =
      ExecuteTrajectory(robot, a.trajectory, &w, nullptr, record_frames ? &a.frames : nullptr);
  if (!a.motion.ok) {
    a.motion.reason = "approach to the bottleneck: " + a.motion.reason;
    return a;
  }
  w.Kinematics();
  a.final_gap = (w.GripperPose().translation() - goal.translation()).norm();
  a.motion = robot.move_to(b);
  if (!a.motion.ok) a.motion.reason = "approach, final move to the bottleneck: " + a.motion.reason;
  return a;
}

MoveResult ExecuteTrajectory(Robot& robot, const Trajectory& traj, World* world,
                             TaskMonitor* monitor, std::vector<RgbdImage>* frames) {
  if (frames) frames->reserve(frames->size() + traj.size());
  for (std::size_t i = 0; i < traj.size(); ++i) {
    if (frames) frames->push_back(robot.observe());
    robot.set_gripper(traj.gripper[i]);
    const MoveResult r = robot.apply_twist(traj.twist[i], traj.dt);
    if (monitor && world) monitor->Update(*world);
    if (!r.ok) return MoveResult::Fail("step " + std::to_string(i) + ": " + r.reason);
  }
  return MoveResult::Ok();
}

namespace {
void Settle(SimRobot& robot, TaskMonitor& monitor, double seconds) {
  const int n = static_cast<int>(std::lround(seconds / 0.05));
  for (int i = 0; i < n; ++i) {
    robot.apply_twist(Twist{}, 0.05);
    monitor.Update(robot.world());
  }
}
}  // namespace

RecordedDemo RecordDemonstration(SimRobot& robot, const ExpertPerturbation& perturbation,
                                 double settle_after, bool record_frames) {
  World& w = robot.world();
  RecordedDemo demo;
  TaskMonitor monitor(w);
  demo.result.bottleneck = BottleneckInWorld(w);
  demo.result.motion = robot.move_to(demo.result.bottleneck);
  if (!demo.result.motion.ok) {
    demo.result.motion.reason = "moving to the bottleneck: " + demo.result.motion.reason;
    return demo;
  }
  demo.trajectory = PlanToTrajectory(w.MocapPose(), ExpertPlan(w, perturbation));
  demo.result.motion = ExecuteTrajectory(robot, demo.trajectory, &w, &monitor,
                                         record_frames ? &demo.frames : nullptr);
  Settle(robot, monitor, settle_after);
  demo.result.status = monitor.Status();
  return demo;
}

EpisodeResult ReplayFromBottleneck(SimRobot& robot, const Trajectory& trajectory,
                                   double settle_after) {
  World& w = robot.world();
  EpisodeResult r;
  TaskMonitor monitor(w);
  r.bottleneck = BottleneckInWorld(w);
  r.motion = robot.move_to(r.bottleneck);
  if (!r.motion.ok) {
    r.motion.reason = "moving to the bottleneck: " + r.motion.reason;
    return r;
  }
  r.motion = ExecuteTrajectory(robot, trajectory, &w, &monitor);
  Settle(robot, monitor, settle_after);
  r.status = monitor.Status();
  return r;
}

}  // namespace rarbot::sim
