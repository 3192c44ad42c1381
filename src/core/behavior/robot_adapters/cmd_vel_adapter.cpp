#include "urgr/behavior/cmd_vel_adapter.hpp"

#include <cmath>
#include <string>

#include "urgr/common/error.hpp"

namespace urgr {
namespace {

double clampFinite(double value, double limit) {
  if (!std::isfinite(value)) return 0.0;
  return value < -limit ? -limit : (value > limit ? limit : value);
}

}  // namespace

std::unique_ptr<RobotAdapter> CmdVelAdapter::create(const AdapterParamReader& params) {
  params.rejectUnknown({"max_vx_mps", "max_vy_mps", "max_yaw_rate"});
  CmdVelAdapterParams p;
  p.max_vx_mps = params.number("max_vx_mps", p.max_vx_mps, 0.05, 10.0, "m/s, |linear.x|");
  p.max_vy_mps = params.number("max_vy_mps", p.max_vy_mps, 0.0, 10.0, "m/s, |linear.y|; 0: no sideways motion");
  p.max_yaw_rate = params.number("max_yaw_rate", p.max_yaw_rate, 0.05, 20.0, "rad/s, |angular.z|");
  return std::make_unique<CmdVelAdapter>(p);
}

void CmdVelAdapter::checkBehavior(const BehaviorConfig& config, const std::string& source) const {
  for (Gesture gesture : kAllGestures) {
    const GestureResponse& g = config.response(gesture);
    const std::string prefix = "gestures." + std::string(gestureName(gesture)) + ".";
    switch (g.kind) {
      case BehaviorKind::SideStep:
        if (params_.max_vy_mps == 0.0) {
          throw Error(source + ": '" + prefix + "behavior' = 'side_step' needs sideways motion, and "
                      "robot.cmd_vel.max_vy_mps = 0 says this base has none (map the gesture to another behaviour)");
        }
        requirePositive(source, prefix + "speed_mps", g.side_step.speed_mps, params_.max_vy_mps,
                        "m/s, robot.cmd_vel.max_vy_mps");
        break;
      case BehaviorKind::Approach:
        requirePositive(source, prefix + "speed_mps", g.approach.speed_mps, params_.max_vx_mps,
                        "m/s, robot.cmd_vel.max_vx_mps");
        requirePositive(source, prefix + "max_yaw_speed", g.approach.max_yaw_speed, params_.max_yaw_rate,
                        "rad/s, robot.cmd_vel.max_yaw_rate");
        break;
      case BehaviorKind::Tilt:
      case BehaviorKind::LieDown:
        // Postures are ignored at run time (said once): the gesture then only holds the base still.
      case BehaviorKind::Keep:
      case BehaviorKind::Halt:
        break;
    }
  }
}

BodyVelocity CmdVelAdapter::velocity(const MotionIntent& intent) {
  if (intent.posture != PostureIntent::Stand) {
    const std::string posture(postureIntentName(intent.posture));
    noteOnce("posture " + posture, "cmd_vel adapter: posture '" + posture +
                                        "' ignored (a cmd_vel base has no posture): it stands still meanwhile");
    return BodyVelocity{};
  }
  if (!intent.walk) return BodyVelocity{};
  BodyVelocity out;
  out.vx = clampFinite(intent.velocity.vx, params_.max_vx_mps);
  out.vy = clampFinite(intent.velocity.vy, params_.max_vy_mps);
  out.yaw_rate = clampFinite(intent.velocity.yaw_rate, params_.max_yaw_rate);
  return out;
}

}  // namespace urgr

URGR_REGISTER_ROBOT_ADAPTER("cmd_vel", &urgr::CmdVelAdapter::create)
