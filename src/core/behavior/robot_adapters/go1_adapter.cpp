#include "urgr/behavior/go1_adapter.hpp"

#include <string>

#include "urgr/common/error.hpp"

namespace urgr {

std::unique_ptr<RobotAdapter> Go1Adapter::create(const AdapterParamReader& params) {
  params.rejectUnknown({"gait_type", "body_height", "foot_raise_height"});
  Go1AdapterParams p;
  const int gait = params.integer("gait_type", static_cast<int>(p.gait), -1000000, 1000000, "");
  if (gait < 1 || gait > 4) {
    throw Error(params.source() + ": '" + params.key("gait_type") + "' = " + std::to_string(gait) +
                " must be 1 (trot), 2 (trot running), 3 (climb stair) or 4 (trot obstacle)");
  }
  p.gait = static_cast<Go1Gait>(gait);
  p.body_height = params.number("body_height", p.body_height, Go1Ranges::kBodyHeightMin, Go1Ranges::kBodyHeightMax,
                                "Go1 bodyHeight delta");
  p.foot_raise_height = params.number("foot_raise_height", p.foot_raise_height, -Go1Ranges::kFootRaiseMax,
                                      Go1Ranges::kFootRaiseMax, "Go1 footRaiseHeight delta");
  return std::make_unique<Go1Adapter>(p);
}

void Go1Adapter::checkBehavior(const BehaviorConfig& config, const std::string& source) const {
  const double yaw_limit = maxYawSpeed(params_.gait);
  for (Gesture gesture : kAllGestures) {
    const GestureResponse& g = config.response(gesture);
    const std::string prefix = "gestures." + std::string(gestureName(gesture)) + ".";
    switch (g.kind) {
      case BehaviorKind::SideStep:
        requireInRange(source, prefix + "speed_mps", g.side_step.speed_mps, Go1Ranges::kMinEffectiveSpeed,
                       Go1Ranges::kVyMax, "m/s; the Go1 does not move below 0.2 and walks sideways at most 1.0");
        break;
      case BehaviorKind::Tilt:
        requireInRange(source, prefix + "pitch_rad", g.tilt.pitch_rad, -Go1Ranges::kPitchMax, Go1Ranges::kPitchMax,
                       "Go1 euler pitch");
        break;
      case BehaviorKind::Approach:
        requireInRange(source, prefix + "speed_mps", g.approach.speed_mps, Go1Ranges::kMinEffectiveSpeed,
                       Go1Ranges::kVxMax, "m/s; the Go1 does not move below 0.2 and trots forward at most 1.5");
        requirePositive(source, prefix + "max_yaw_speed", g.approach.max_yaw_speed, yaw_limit,
                        "rad/s, the Go1 limit of this gait");
        break;
      case BehaviorKind::Keep:
      case BehaviorKind::Halt:
      case BehaviorKind::LieDown:
        break;
    }
  }
}

Go1Command Go1Adapter::go1Command(const MotionIntent& intent) const {
  Go1Command command;
  command.body_height = params_.body_height;
  command.foot_raise_height = params_.foot_raise_height;
  switch (intent.posture) {
    case PostureIntent::LieDown:
      command.mode = Go1Mode::StandDown;
      break;
    case PostureIntent::StandUp:
      command.mode = Go1Mode::StandUp;
      break;
    case PostureIntent::Tilt:
      command.mode = Go1Mode::ForceStand;
      command.euler[1] = intent.pitch_rad;
      break;
    case PostureIntent::Stand:
      if (!intent.walk) {
        command.mode = Go1Mode::Idle;
        break;
      }
      command.mode = Go1Mode::Walk;
      command.gait = params_.gait;
      command.vx = intent.velocity.vx;
      command.vy = intent.velocity.vy;
      command.yaw_speed = intent.velocity.yaw_rate;
      break;
  }
  return clampToGo1Ranges(command);
}

}  // namespace urgr

URGR_REGISTER_ROBOT_ADAPTER("go1", &urgr::Go1Adapter::create)
