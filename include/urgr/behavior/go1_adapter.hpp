// The Go1 adapter: a MotionIntent as the Go1 high-level command (unitree_legged_sdk 3.8 HighCmd), in
// the Go1's modes and ranges (behavior_command.hpp). Parameters, robot.go1.<key>: gait_type (1 trot,
// 2 trot running, 3 climb stair, 4 trot obstacle), body_height and foot_raise_height (m, deltas to the
// Go1's defaults).
//
// Modes: lie down -> 5 (stand down); stand up -> 6; tilt -> 1 (force stand, euler pitch); walk -> 2
// with the gait (zero velocity walks on the spot); stop -> 0 (idle stand). Every command goes through
// clampToGo1Ranges.
#pragma once

#include "urgr/behavior/robot_adapter.hpp"

namespace urgr {

struct Go1AdapterParams {
  Go1Gait gait = Go1Gait::Trot;
  double body_height = 0.0;        // m, delta to the Go1 default
  double foot_raise_height = 0.0;  // m, delta to the Go1 default
};

class Go1Adapter : public RobotAdapter {
 public:
  explicit Go1Adapter(const Go1AdapterParams& params = {}) : params_(params) {}

  /// Reads robot.go1.*; an Error names a key out of range.
  static std::unique_ptr<RobotAdapter> create(const AdapterParamReader& params);

  std::string name() const override { return "go1"; }
  void checkBehavior(const BehaviorConfig& config, const std::string& source) const override;
  RobotCommand command(const MotionIntent& intent) override { return go1Command(intent); }
  RobotCommand stopCommand() const override { return Go1Command{}; }

  /// command() without the variant.
  Go1Command go1Command(const MotionIntent& intent) const;
  const Go1AdapterParams& params() const { return params_; }

 private:
  Go1AdapterParams params_;
};

}  // namespace urgr
