// Physical success predicates of the five tasks, computed from the simulator state only (the
// object must have got there through contact physics; nothing is teleported):
//   grasp         object lifted >= lift_height (0.10 m) above its rest height, held hold_time (2 s)
//   pour          >= pour_fraction (60%) of the particles that started in the held cup rest
//                 inside the container
//   close_bottle  the held cap seated on the neck: radial offset <= radial_clearance (4 mm),
//                 lower edge within 4 mm of its seated height, upright
//   insert_bread  the held slice inside the toaster slot, its bottom >= insert_depth below the top
//   unscrew       the cap's hinge turned >= unscrew_angle (pi)
// Parameters come from ObjectSpec::params (catalog.cc lists them).
#pragma once

#include <string>

#include "rarbot/sim/world.h"

namespace rarbot::sim {

struct TaskStatus {
  bool success = false;
  double progress = 0;  // task-specific measure in [0, 1] (1 = criterion met)
  std::string detail;   // human-readable measurement, e.g. "lift 0.112 m, held 1.40 s"
};

// Watches one episode. Construct right after World::Reset (it records the rest state), call
// Update() after every control step (grasp needs the hold time), read Status() at the end.
class TaskMonitor {
 public:
  explicit TaskMonitor(const World& world);
  void Update(const World& world);
  TaskStatus Status() const { return status_; }
  const std::string& task() const { return task_; }

 private:
  TaskStatus Evaluate(const World& world);
  std::string task_;
  double rest_z_ = 0;
  double hold_start_ = -1;
  bool ever_success_ = false;
  double held_for_ = 0;  // the longest hold once it met hold_time
  TaskStatus status_;
};

// Convenience: the instantaneous predicate (grasp: lifted now, ignoring the hold time).
TaskStatus EvaluateTaskNow(const World& world, double rest_z);

}  // namespace rarbot::sim
