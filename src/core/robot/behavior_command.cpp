#include "urgr/robot/behavior_command.hpp"

#include <cmath>

namespace urgr {

Go1Command clampToGo1Ranges(const Go1Command& command) {
  auto clamp = [](double value, double lo, double hi) {
    if (!std::isfinite(value)) return 0.0;
    return value < lo ? lo : (value > hi ? hi : value);
  };
  Go1Command out = command;
  out.vx = clamp(command.vx, Go1Ranges::kVxMin, Go1Ranges::kVxMax);
  out.vy = clamp(command.vy, -Go1Ranges::kVyMax, Go1Ranges::kVyMax);
  const double yaw_limit = maxYawSpeed(command.gait);
  out.yaw_speed = clamp(command.yaw_speed, -yaw_limit, yaw_limit);
  out.euler[0] = clamp(command.euler[0], -Go1Ranges::kRollMax, Go1Ranges::kRollMax);
  out.euler[1] = clamp(command.euler[1], -Go1Ranges::kPitchMax, Go1Ranges::kPitchMax);
  out.euler[2] = clamp(command.euler[2], -Go1Ranges::kYawMax, Go1Ranges::kYawMax);
  out.body_height = clamp(command.body_height, Go1Ranges::kBodyHeightMin, Go1Ranges::kBodyHeightMax);
  out.foot_raise_height =
      clamp(command.foot_raise_height, -Go1Ranges::kFootRaiseMax, Go1Ranges::kFootRaiseMax);
  return out;
}

double maxYawSpeed(Go1Gait gait) {
  return gait == Go1Gait::ClimbStair ? Go1Ranges::kYawSpeedMaxStair : Go1Ranges::kYawSpeedMax;
}

}  // namespace urgr
