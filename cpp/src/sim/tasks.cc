#include "rarbot/sim/tasks.h"

#include <mujoco/mujoco.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <stdexcept>

namespace rarbot::sim {
namespace {

double Param(const World& w, const char* key) {
  const auto& p = w.object().params;
  const auto it = p.find(key);
  if (it == p.end())
    throw std::invalid_argument("task " + w.object().task + " of object '" + w.object().name +
                                "': missing ObjectSpec param \"" + key + "\"");
  return it->second;
}

std::string Fmt(const char* fmt, double a, double b = 0, double c = 0) {
  char buf[160];
  std::snprintf(buf, sizeof(buf), fmt, a, b, c);
  return buf;
}

// Pose of the held body in the object frame.
SE3 HeldInObject(const World& w) { return w.ObjectPose().inverse() * w.BodyPose(kHeldBody); }

TaskStatus Pour(const World& w) {
  const int n = static_cast<int>(Param(w, "particles"));
  const double rim = Param(w, "rim_z"), r_open = Param(w, "opening_radius"),
               frac = Param(w, "pour_fraction");
  const double r_bottom =
      w.object().params.count("inner_radius_bottom") ? Param(w, "inner_radius_bottom") : r_open;
  const SE3 T_OW = w.ObjectPose().inverse();
  const SE3 T_HW = w.BodyPose(kHeldBody).inverse();
  const double cup_h = w.object().params.count("cup_height") ? Param(w, "cup_height") : 0.0;
  const double cup_r =
      w.object().params.count("cup_inner_radius") ? Param(w, "cup_inner_radius") : 0.0;
  int inside = 0;
  for (int i = 0; i < n; ++i) {
    const std::string name = "particle_" + std::to_string(i);
    const Vec3 p = T_OW * w.BodyPose(name).translation();
    const double r_allowed = r_bottom + (r_open - r_bottom) * std::clamp(p.z() / rim, 0.0, 1.0);
    // z > -1 cm: a particle pressed into the container's bottom still counts as inside it.
    const Vec3 in_cup = T_HW * w.BodyPose(name).translation();
    const bool still_in_cup =
        in_cup.z() > -0.01 && in_cup.z() < cup_h && in_cup.head<2>().norm() < cup_r + 0.002;
    const bool in = !still_in_cup && p.z() > -0.01 && p.z() < rim &&
                    p.head<2>().norm() < r_allowed &&
                    w.BodyLinearVelocity(name).norm() < 0.05;  // at rest in the container
    inside += in;
  }
  TaskStatus s;
  s.progress = std::min(1.0, inside / (frac * n));
  s.success = inside >= frac * n;
  s.detail =
      Fmt("%.0f of %.0f particles in the container (need %.0f)", inside, n, std::ceil(frac * n));
  return s;
}

TaskStatus CloseBottle(const World& w) {
  const SE3 H = HeldInObject(w);
  const double clearance = Param(w, "radial_clearance");
  const double seated_z = Param(w, "neck_top_z") - Param(w, "cap_inner_depth");
  const double radial = H.translation().head<2>().norm();
  const double dz = H.translation().z() - seated_z;
  const double upright = H.linear()(2, 2);
  TaskStatus s;
  s.success = radial <= clearance && std::abs(dz) <= 0.004 && upright > 0.99;
  s.progress =
      s.success
          ? 1.0
          : std::clamp(1.0 - std::max(radial - clearance, std::abs(dz) - 0.004) / 0.05, 0.0, 0.99);
  s.detail =
      Fmt("cap radial offset %.4f m (<= %.4f), height above seated %.4f m", radial, clearance, dz);
  return s;
}

TaskStatus InsertBread(const World& w) {
  const SE3 H = HeldInObject(w);
  const Vec3 p = H.translation();  // slice frame: bottom centre
  const double top = Param(w, "top_z"), depth = Param(w, "insert_depth");
  const double hl = Param(w, "slot_half_length"), hw = Param(w, "slot_half_width");
  const bool in_slot = std::abs(p.x()) <= hl && std::abs(p.y()) <= hw;
  const double below = top - p.z();
  TaskStatus s;
  s.success = in_slot && below >= depth;
  s.progress = in_slot ? std::clamp(below / depth, 0.0, 1.0) : 0.0;
  if (!s.success && s.progress >= 1.0) s.progress = 0.99;
  s.detail = Fmt("slice bottom %.4f m below the top (need %.3f), slot offset %.4f m", below, depth,
                 std::abs(p.y()));
  if (!in_slot) s.detail += " (outside the slot)";
  return s;
}

TaskStatus Unscrew(const World& w) {
  const double angle = std::abs(w.JointPosition("object_cap_hinge"));
  const double need = Param(w, "unscrew_angle");
  TaskStatus s;
  s.success = angle >= need;
  s.progress = std::clamp(angle / need, 0.0, 1.0);
  s.detail = Fmt("cap turned %.1f deg (need %.1f)", angle * 180 / M_PI, need * 180 / M_PI);
  return s;
}

}  // namespace

TaskStatus EvaluateTaskNow(const World& w, double rest_z) {
  const std::string& task = w.object().task;
  if (task == "grasp") {
    const double lift = w.ObjectPose().translation().z() - rest_z;
    const double need = Param(w, "lift_height");
    TaskStatus s;
    // Lifted and held by the fingers (not, say, thrown on top of something).
    const bool touching =
        w.InContact(kLeftFingerBody, kObjectBody) || w.InContact(kRightFingerBody, kObjectBody);
    s.success = lift >= need && touching;
    s.progress = std::clamp(lift / need, 0.0, 1.0);
    s.detail = Fmt("lift %.4f m (need %.3f)", lift, need);
    return s;
  }
  if (task == "pour") return Pour(w);
  if (task == "close_bottle") return CloseBottle(w);
  if (task == "insert_bread") return InsertBread(w);
  if (task == "unscrew") return Unscrew(w);
  throw std::invalid_argument("unknown task '" + task + "' of object '" + w.object().name + "'");
}

TaskMonitor::TaskMonitor(const World& world) : task_(world.object().task) {
  rest_z_ = world.ObjectPose().translation().z();
  status_ = EvaluateTaskNow(world, rest_z_);
  if (task_ == "grasp") status_.success = false;
}

void TaskMonitor::Update(const World& world) { status_ = Evaluate(world); }

TaskStatus TaskMonitor::Evaluate(const World& world) {
  TaskStatus now = EvaluateTaskNow(world, rest_z_);
  if (task_ != "grasp") return now;
  const double hold = Param(world, "hold_time");
  if (now.success) {
    if (hold_start_ < 0) hold_start_ = world.time();
  } else {
    hold_start_ = -1;
  }
  const double held = hold_start_ < 0 ? 0.0 : world.time() - hold_start_;
  if (held >= hold) {
    ever_success_ = true;
    held_for_ = std::max(held_for_, held);
  }
  now.detail += Fmt(", held %.2f s (need %.1f)", held, hold);
  // The verdict is the paper's (lifted and held for hold_time, at any time); a grasp that met
  // it and dropped the object later says so, so the record does not contradict itself.
  if (ever_success_ && !now.success)
    now.detail += Fmt("; met earlier (held %.2f s), dropped since", held_for_);
  now.success = ever_success_;
  now.progress = ever_success_ ? 1.0 : std::min(now.progress, 0.99);
  return now;
}

}  // namespace rarbot::sim
