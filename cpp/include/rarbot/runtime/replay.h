// The replay phase of Algorithm 2: stream the retrieved demonstration's end-effector twists at
// its dt through Robot::apply_twist, with gripper commands (set_gripper when the command
// changes), every twist checked against the safety limits first.
#pragma once

#include "rarbot/robot.h"
#include "rarbot/runtime/episode_record.h"
#include "rarbot/runtime/memory.h"
#include "rarbot/runtime/safety.h"

namespace rarbot::runtime {

// Returns kSuccess when every step was sent, a failure Outcome otherwise (robot not stopped here).
// record.replay_steps counts the twists sent.
Status Replay(Robot& robot, const DemoTrajectory& trajectory, const SafetyLimits& limits,
              EpisodeRecord& record);

}  // namespace rarbot::runtime
