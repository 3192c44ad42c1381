// What the behaviour layer wants the robot to do at one tick, in terms every robot understands: a body
// velocity in the REP-103 base frame (x forward, y left, yaw counter-clockwise) and a posture. It says
// nothing about a robot's modes or limits: a RobotAdapter (robot_adapter.hpp) turns it into one robot's
// command, inside that robot's ranges.
#pragma once

#include <cstdint>
#include <string_view>

namespace urgr {

/// A body velocity in the REP-103 base frame.
struct BodyVelocity {
  double vx = 0.0;        // m/s forward
  double vy = 0.0;        // m/s to the left
  double yaw_rate = 0.0;  // rad/s counter-clockwise

  bool isZero() const { return vx == 0.0 && vy == 0.0 && yaw_rate == 0.0; }
};

enum class PostureIntent : std::uint8_t {
  Stand,    // stand on its feet (or wheels): the only posture a velocity applies in
  Tilt,     // stand still with the body pitched by MotionIntent::pitch_rad
  LieDown,  // lie down (and stay lying)
  StandUp,  // get up from lying: nothing else may move until the behaviour says Stand
};

/// "stand", "tilt", "lie_down", "stand_up".
std::string_view postureIntentName(PostureIntent posture);

struct MotionIntent {
  PostureIntent posture = PostureIntent::Stand;
  double pitch_rad = 0.0;  // Tilt only; REP-103 pitch about y (left): positive pitches the nose down
  // Stand only: true commands `velocity` (zero included: a legged robot walks on the spot, ready to
  // move); false is a stop: stand still.
  bool walk = false;
  BodyVelocity velocity;

  /// Stand still: no velocity, no tilt.
  static MotionIntent stop() { return MotionIntent{}; }
  bool isStop() const { return posture == PostureIntent::Stand && !walk; }
  /// A non-zero velocity is commanded.
  bool moves() const { return posture == PostureIntent::Stand && walk && !velocity.isZero(); }
};

}  // namespace urgr
