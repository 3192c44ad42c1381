// The Go1 high-level command in core terms (unitree_legged_sdk 3.8 HighCmd, the fields urgr sets),
// and the documented ranges of the real robot. The behaviour state machine produces it, the simulator
// consumes it, and the ROS nodes copy it field by field into urgr/HighCmd or
// unitree_legged_msgs/HighCmd. Frames follow REP-103: x forward, y left, yaw counter-clockwise.
#pragma once

#include <array>
#include <cstdint>

namespace urgr {

/// HighCmd.mode values of unitree_legged_sdk 3.8.
enum class Go1Mode : std::uint8_t {
  Idle = 0,           // default stand
  ForceStand = 1,     // stand, body attitude from euler + bodyHeight
  Walk = 2,           // velocity walking (velocity + yawSpeed)
  StandDown = 5,      // position stand down (lie)
  StandUp = 6,        // position stand up
  Damping = 7,
  RecoveryStand = 8,
};

/// HighCmd.gaitType values.
enum class Go1Gait : std::uint8_t { Idle = 0, Trot = 1, TrotRunning = 2, ClimbStair = 3, TrotObstacle = 4 };

/// Ranges of the Go1 high-level interface (from the SDK 3.8 documentation).
struct Go1Ranges {
  static constexpr double kVxMin = -1.1, kVxMax = 1.5;      // m/s, trot
  static constexpr double kVyMax = 1.0;                      // m/s, |vy|
  static constexpr double kYawSpeedMax = 4.0;                // rad/s, |yawSpeed|
  static constexpr double kYawSpeedMaxStair = 0.7;           // rad/s, |yawSpeed| in the stair gait
  static constexpr double kRollMax = 0.75, kPitchMax = 0.75, kYawMax = 0.6;  // rad, |euler|
  static constexpr double kBodyHeightMin = -0.13, kBodyHeightMax = 0.03;     // m, delta
  static constexpr double kFootRaiseMax = 0.08;              // m, |delta| (keeps the foot height >= 0)
  /// Below this planar speed the real robot does not move at all.
  static constexpr double kMinEffectiveSpeed = 0.2;          // m/s
  /// The header bytes and levelFlag a Go1 accepts; commands with another levelFlag are ignored.
  static constexpr std::uint8_t kHead0 = 0xFE, kHead1 = 0xEF, kLevelFlagHigh = 0xEE;
};

struct Go1Command {
  Go1Mode mode = Go1Mode::Idle;
  Go1Gait gait = Go1Gait::Idle;
  std::uint8_t speed_level = 0;
  double foot_raise_height = 0.0;       // m, delta to the default 0.08
  double body_height = 0.0;             // m, delta to the default 0.28
  std::array<double, 3> euler{};        // roll, pitch, yaw (rad), used in ForceStand
  double vx = 0.0, vy = 0.0;            // m/s, body frame, used in Walk
  double yaw_speed = 0.0;               // rad/s, used in Walk

  bool hasVelocity() const { return vx != 0.0 || vy != 0.0 || yaw_speed != 0.0; }
};

/// Every field clamped to Go1Ranges; NaN or infinite values become 0, so that a numeric fault
/// upstream can never reach the robot as a command.
Go1Command clampToGo1Ranges(const Go1Command& command);

/// The yawSpeed limit of a gait.
double maxYawSpeed(Go1Gait gait);

}  // namespace urgr
