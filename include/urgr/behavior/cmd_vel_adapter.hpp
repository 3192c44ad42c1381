// The cmd_vel adapter: a MotionIntent as a body velocity for a generic base (geometry_msgs/Twist on
// cmd_vel: linear.x, linear.y, angular.z). A base has no posture: lie down, stand up and tilt are
// ignored (the base stands still, as the behaviour's timings run), each said once in the log.
// Parameters, robot.cmd_vel.<key>: max_vx_mps, max_vy_mps (0: a base that cannot move sideways) and
// max_yaw_rate; every velocity is clamped to them, and the behaviour config is refused when it asks
// for more.
#pragma once

#include "urgr/behavior/robot_adapter.hpp"

namespace urgr {

struct CmdVelAdapterParams {
  double max_vx_mps = 1.0;    // |linear.x|
  double max_vy_mps = 1.0;    // |linear.y|; 0 for a differential drive
  double max_yaw_rate = 2.0;  // |angular.z|, rad/s
};

class CmdVelAdapter : public RobotAdapter {
 public:
  explicit CmdVelAdapter(const CmdVelAdapterParams& params = {}) : params_(params) {}

  /// Reads robot.cmd_vel.*; an Error names a key out of range.
  static std::unique_ptr<RobotAdapter> create(const AdapterParamReader& params);

  std::string name() const override { return "cmd_vel"; }
  void checkBehavior(const BehaviorConfig& config, const std::string& source) const override;
  RobotCommand command(const MotionIntent& intent) override { return velocity(intent); }
  RobotCommand stopCommand() const override { return BodyVelocity{}; }

  /// command() without the variant.
  BodyVelocity velocity(const MotionIntent& intent);
  const CmdVelAdapterParams& params() const { return params_; }

 private:
  CmdVelAdapterParams params_;
};

}  // namespace urgr
