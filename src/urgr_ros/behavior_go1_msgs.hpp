// The Go1 message types the behaviour node and the simulator speak, and the field copy between them
// and urgr::Go1Command. Built with -DURGR_WITH_UNITREE_LEGGED_MSGS (CMake option of the same name,
// when unitree_legged_msgs is found) they are the real unitree_legged_msgs types, so behavior_node
// talks to unitree_legged_real's ros_udp directly; otherwise urgr's field-identical copies. The
// conversions are templates because both variants have the same field names.
#pragma once

#ifdef URGR_WITH_UNITREE_LEGGED_MSGS
#include <unitree_legged_msgs/HighCmd.h>
#include <unitree_legged_msgs/HighState.h>
#else
#include <urgr/HighCmd.h>
#include <urgr/HighState.h>
#endif

#include "urgr/robot/behavior_command.hpp"

namespace urgr_ros {

#ifdef URGR_WITH_UNITREE_LEGGED_MSGS
using HighCmdMsg = unitree_legged_msgs::HighCmd;
using HighStateMsg = unitree_legged_msgs::HighState;
#else
using HighCmdMsg = urgr::HighCmd;
using HighStateMsg = urgr::HighState;
#endif

/// A complete HighCmd: head {0xFE, 0xEF}, levelFlag 0xEE (the robot ignores any other), every other
/// field from `command` or zero.
template <class HighCmdT>
HighCmdT toHighCmd(const urgr::Go1Command& command) {
  HighCmdT msg;  // generated messages value-initialise every field to zero
  msg.head[0] = urgr::Go1Ranges::kHead0;
  msg.head[1] = urgr::Go1Ranges::kHead1;
  msg.levelFlag = urgr::Go1Ranges::kLevelFlagHigh;
  msg.mode = static_cast<std::uint8_t>(command.mode);
  msg.gaitType = static_cast<std::uint8_t>(command.gait);
  msg.speedLevel = command.speed_level;
  msg.footRaiseHeight = static_cast<float>(command.foot_raise_height);
  msg.bodyHeight = static_cast<float>(command.body_height);
  for (std::size_t i = 0; i < 3; ++i) msg.euler[i] = static_cast<float>(command.euler[i]);
  msg.velocity[0] = static_cast<float>(command.vx);
  msg.velocity[1] = static_cast<float>(command.vy);
  msg.yawSpeed = static_cast<float>(command.yaw_speed);
  return msg;
}

/// The command fields of a HighCmd (its header bytes are checked by the receiver).
template <class HighCmdT>
urgr::Go1Command fromHighCmd(const HighCmdT& msg) {
  urgr::Go1Command command;
  command.mode = static_cast<urgr::Go1Mode>(msg.mode);
  command.gait = static_cast<urgr::Go1Gait>(msg.gaitType);
  command.speed_level = msg.speedLevel;
  command.foot_raise_height = msg.footRaiseHeight;
  command.body_height = msg.bodyHeight;
  for (std::size_t i = 0; i < 3; ++i) command.euler[i] = msg.euler[i];
  command.vx = msg.velocity[0];
  command.vy = msg.velocity[1];
  command.yaw_speed = msg.yawSpeed;
  return command;
}

}  // namespace urgr_ros
