// A kinematic model of a Go1 on its high-level interface, for tests and the demo: what the robot
// does with a stream of HighCmd. It models what matters to the behaviour layer, not legs:
// - mode 2 walks at the commanded body velocity, reached with acceleration limits; a planar speed
//   below 0.2 m/s does not move the robot (as on the real one);
// - mode 0/1 stand (decelerating first); mode 1 also tilts the body toward euler, rate limited;
// - mode 5 (and 7) stands down, mode 6 (and 8) stands up, each taking its real time; a lying robot
//   ignores every other mode, so a sender that forgets mode 6 never moves it;
// - commands with a wrong levelFlag are ignored, like the real robot;
// - when commands stop arriving for command_timeout_s it stops by itself (as a careful bridge would),
//   keeping its posture.
// Frames: odom is fixed at the start pose; base_link is the body (REP-103).
#pragma once

#include <array>
#include <optional>

#include "urgr/robot/behavior_command.hpp"

namespace urgr {

struct Go1SimParams {
  double max_linear_accel = 1.5;      // m/s^2 per axis
  double max_yaw_accel = 4.0;         // rad/s^2
  double euler_rate = 1.5;            // rad/s, body attitude change in force stand
  double stand_down_time_s = 1.5;     // full stand -> lying
  double stand_up_time_s = 1.5;       // lying -> full stand
  double command_timeout_s = 0.25;    // no command for this long: stop
  double stand_height_m = 0.28;       // Go1 default body height
  double lying_height_m = 0.08;
};

enum class Go1SimPosture { Standing, StandingDown, Lying, StandingUp };

struct Go1SimState {
  double x = 0.0, y = 0.0, yaw = 0.0;          // pose of the legs' frame in odom
  double vx = 0.0, vy = 0.0, yaw_rate = 0.0;   // body-frame velocity
  std::array<double, 3> euler{};               // body attitude relative to the legs (roll, pitch, yaw)
  double body_height = 0.28;                   // m above the ground
  double stand_fraction = 1.0;                 // 0 lying .. 1 standing
  Go1SimPosture posture = Go1SimPosture::Standing;
  Go1Mode mode = Go1Mode::Idle;                // the mode being executed (high_state.mode)
  bool command_timed_out = true;               // no fresh command: the robot stops on its own
  unsigned long ignored_commands = 0;          // wrong levelFlag / head
};

class Go1Sim {
 public:
  /// Throws urgr::Error for a non-positive time or limit.
  explicit Go1Sim(const Go1SimParams& params);

  /// A HighCmd received at `now`. Returns false (and ignores it) when the header bytes are wrong.
  bool command(const Go1Command& command, std::uint8_t head0, std::uint8_t head1, std::uint8_t level_flag,
               double now);

  /// Advances the model to `now` (steps longer than 0.1 s are split, so a stall cannot teleport it).
  void step(double now);

  const Go1SimState& state() const { return state_; }
  const Go1SimParams& params() const { return params_; }

 private:
  void integrate(double dt, const Go1Command& command);

  Go1SimParams params_;
  Go1SimState state_;
  Go1Command command_;
  std::optional<double> last_command_time_;
  std::optional<double> last_step_time_;
};

}  // namespace urgr
