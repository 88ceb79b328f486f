// rarbot-deploy's robots: what --robot names, opened one at a time. The simulator in process
// gives one robot per selected catalog object; a gRPC server or a plugin is one robot, whatever
// it serves.
#pragma once

#include <functional>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "rarbot/robot.h"

#if defined(RARBOT_HAS_sim)
#include "rarbot/sim/sim_robot.h"
#endif

namespace rarbot::deploy {

struct RobotOptions {
  std::string url = "sim";            // sim | grpc://HOST:PORT | plugin:PATH.so
  std::string robot_config;           // plugin: JSON file handed to rarbot_robot_create
  std::string objects = "split:all";  // sim in process: names or split:NAME
  int max_objects = 0;
  std::uint64_t catalog_seed = 0;
  double workspace_margin = 0.05;  // sim in process: margin of the workspace box (m)
  // Wall-clock deadlines of the calls (s): the gRPC client's, and the runtime's call guard
  // (RuntimeConfig::deadlines) for every robot. A slow simulator or a long reach needs more.
  double query_deadline_s = 2.0;    // ee_pose, now, info, set_gripper, gripper_state
  double observe_deadline_s = 5.0;  // observe
  double motion_deadline_s = 60.0;  // move_to, move_by, connect
  double twist_margin_s = 1.0;      // apply_twist: dt + this
};

struct OpenedRobot {
  std::string label;  // object name (sim in process) or the URL
  std::shared_ptr<Robot> robot;
#if defined(RARBOT_HAS_sim)
  sim::SimRobot* sim = nullptr;  // in process only: the video recorder hooks into its physics
#endif
};

// One opener per robot of the run, in order. Throws std::invalid_argument naming the flag.
std::vector<std::function<OpenedRobot()>> RobotOpeners(const RobotOptions& options);

// Empty when the robot is reachable; otherwise why it is lost (a gRPC server gone).
std::string ConnectionError(Robot& robot);

}  // namespace rarbot::deploy
