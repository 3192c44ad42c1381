#include "urgr/robot/go1_sim.hpp"

#include <algorithm>
#include <cmath>
#include <string>

#include "urgr/common/error.hpp"

namespace urgr {
namespace {

constexpr double kMaxSubstep = 0.01;  // s
constexpr double kMaxStep = 0.1;      // s; a longer gap (a stalled process) is not simulated
constexpr double kStoppedSpeed = 0.05;

double approach(double value, double target, double max_change) {
  return value + std::clamp(target - value, -max_change, max_change);
}

void requirePositive(double value, const char* name) {
  if (!(value > 0.0) || !std::isfinite(value)) {
    throw Error(std::string("go1 simulator: '") + name + "' = " + std::to_string(value) + " must be > 0");
  }
}

}  // namespace

Go1Sim::Go1Sim(const Go1SimParams& params) : params_(params) {
  requirePositive(params.max_linear_accel, "max_linear_accel");
  requirePositive(params.max_yaw_accel, "max_yaw_accel");
  requirePositive(params.euler_rate, "euler_rate");
  requirePositive(params.stand_down_time_s, "stand_down_time_s");
  requirePositive(params.stand_up_time_s, "stand_up_time_s");
  requirePositive(params.command_timeout_s, "command_timeout_s");
  requirePositive(params.stand_height_m, "stand_height_m");
  if (!(params.lying_height_m >= 0.0 && params.lying_height_m < params.stand_height_m)) {
    throw Error("go1 simulator: 'lying_height_m' = " + std::to_string(params.lying_height_m) +
                " must be in [0, stand_height_m)");
  }
  state_.body_height = params.stand_height_m;
}

bool Go1Sim::command(const Go1Command& command, std::uint8_t head0, std::uint8_t head1,
                     std::uint8_t level_flag, double now) {
  if (head0 != Go1Ranges::kHead0 || head1 != Go1Ranges::kHead1 || level_flag != Go1Ranges::kLevelFlagHigh) {
    ++state_.ignored_commands;
    return false;
  }
  command_ = clampToGo1Ranges(command);
  last_command_time_ = now;
  return true;
}

void Go1Sim::step(double now) {
  if (!last_step_time_) {
    last_step_time_ = now;
    return;
  }
  double dt = std::min(now - *last_step_time_, kMaxStep);
  last_step_time_ = now;
  if (!(dt > 0.0)) return;
  state_.command_timed_out = !last_command_time_ || now - *last_command_time_ > params_.command_timeout_s;
  // A silent sender means "stop", in whatever posture the robot is.
  const Go1Command effective = state_.command_timed_out ? Go1Command{} : command_;
  while (dt > 1e-9) {
    const double sub = std::min(dt, kMaxSubstep);
    integrate(sub, effective);
    dt -= sub;
  }
}

void Go1Sim::integrate(double dt, const Go1Command& command) {
  Go1SimState& s = state_;
  const bool wants_down = command.mode == Go1Mode::StandDown || command.mode == Go1Mode::Damping;
  const bool wants_up = command.mode == Go1Mode::StandUp || command.mode == Go1Mode::RecoveryStand;
  const bool stopped = std::hypot(s.vx, s.vy) < kStoppedSpeed && std::fabs(s.yaw_rate) < kStoppedSpeed;

  switch (s.posture) {
    case Go1SimPosture::Standing:
      if (wants_down && stopped) s.posture = Go1SimPosture::StandingDown;
      break;
    case Go1SimPosture::StandingDown:
      if (wants_up) s.posture = Go1SimPosture::StandingUp;
      break;
    case Go1SimPosture::Lying:
      if (wants_up) s.posture = Go1SimPosture::StandingUp;
      break;
    case Go1SimPosture::StandingUp:
      if (wants_down) s.posture = Go1SimPosture::StandingDown;
      break;
  }
  if (s.posture == Go1SimPosture::StandingDown) {
    s.stand_fraction -= dt / params_.stand_down_time_s;
    if (s.stand_fraction <= 0.0) {
      s.stand_fraction = 0.0;
      s.posture = Go1SimPosture::Lying;
    }
  } else if (s.posture == Go1SimPosture::StandingUp) {
    s.stand_fraction += dt / params_.stand_up_time_s;
    if (s.stand_fraction >= 1.0) {
      s.stand_fraction = 1.0;
      s.posture = Go1SimPosture::Standing;
    }
  }

  const bool standing = s.posture == Go1SimPosture::Standing;
  double target_vx = 0.0, target_vy = 0.0, target_yaw_rate = 0.0;
  if (standing && command.mode == Go1Mode::Walk) {
    target_vx = command.vx;
    target_vy = command.vy;
    if (std::hypot(target_vx, target_vy) < Go1Ranges::kMinEffectiveSpeed) target_vx = target_vy = 0.0;
    target_yaw_rate = command.yaw_speed;
  }
  s.vx = approach(s.vx, target_vx, params_.max_linear_accel * dt);
  s.vy = approach(s.vy, target_vy, params_.max_linear_accel * dt);
  s.yaw_rate = approach(s.yaw_rate, target_yaw_rate, params_.max_yaw_accel * dt);

  const bool force_stand = standing && command.mode == Go1Mode::ForceStand;
  for (std::size_t i = 0; i < 3; ++i) {
    const double target = force_stand ? command.euler[i] : 0.0;
    s.euler[i] = approach(s.euler[i], target, params_.euler_rate * dt);
  }
  const double height_delta = standing ? command.body_height : 0.0;
  s.body_height = params_.lying_height_m +
                  s.stand_fraction * (params_.stand_height_m - params_.lying_height_m) + height_delta;

  const double c = std::cos(s.yaw), sn = std::sin(s.yaw);
  s.x += (s.vx * c - s.vy * sn) * dt;
  s.y += (s.vx * sn + s.vy * c) * dt;
  s.yaw = std::remainder(s.yaw + s.yaw_rate * dt, 2.0 * M_PI);

  switch (s.posture) {
    case Go1SimPosture::Standing:
      s.mode = (command.mode == Go1Mode::Walk || command.mode == Go1Mode::ForceStand) ? command.mode
                                                                                      : Go1Mode::Idle;
      break;
    case Go1SimPosture::StandingDown:
    case Go1SimPosture::Lying:
      s.mode = Go1Mode::StandDown;
      break;
    case Go1SimPosture::StandingUp:
      s.mode = Go1Mode::StandUp;
      break;
  }
}

}  // namespace urgr
