// What the behaviour layer accepts from a urgr/GestureStamped, checked field by field before the state
// machine sees it. ROS-free: behavior_node copies the message into GestureMessage, and every rule about
// which values may move the robot lives here and in behavior.cpp, where tests and fuzzers reach it.
//
// The rules (docs/RELIABILITY.md lists what the robot does on each):
// - gesture: a known id; gesture_name: empty or the id's name in any case ("BECKONING" is the
//   message constant's own spelling); a mismatch is a fault, not a guess at which one is right;
// - confidence finite in [0, 1]; probabilities exactly one per class, each finite in [0, 1], or empty
//   with confidence 0 (no classifier ran);
// - arm: "", "left" or "right" (any case);
// - with user_found, distance and bearing are NaN (unknown, as the message documents) or plausible:
//   distance in (0, user.max_range_m], |bearing| <= user.max_bearing_rad. Anything else (inf, a
//   negative or a 1e9 m range, a user behind the camera) is a fault;
// - without user_found, the user fields are not read.
// A fault stops the robot and disables motion until the enable service is called again.
#pragma once

#include <limits>
#include <optional>
#include <string>
#include <vector>

#include "urgr/behavior/behavior.hpp"
#include "urgr/behavior/behavior_config.hpp"

namespace urgr {

/// The fields of a urgr/GestureStamped the behaviour layer acts on, as they arrived.
struct GestureMessage {
  int gesture = 0;
  std::string gesture_name;
  double confidence = 0.0;
  std::vector<double> probabilities;
  bool user_found = false;
  int user_id = kNoUser;
  std::string arm;
  double distance_m = std::numeric_limits<double>::quiet_NaN();
  bool distance_is_upper_bound = false;
  double bearing_rad = std::numeric_limits<double>::quiet_NaN();
};

struct GestureMessageCheck {
  std::optional<GestureObservation> observation;  // set when the message may be acted on
  std::string field;                              // otherwise: the first field at fault ...
  std::string problem;                            // ... and what is wrong with it, for the fault's log line

  bool ok() const { return observation.has_value(); }
  /// "bad GestureStamped: 'bearing' = inf is not a finite angle ..." (empty when ok).
  std::string describe() const;
};

/// Checks every field the behaviour layer reads; never throws.
GestureMessageCheck checkGestureMessage(const GestureMessage& message, const BehaviorConfig& config);

/// Whether a range and a bearing are known and plausible under `limits`: what an approach needs to
/// start and to go on.
bool userPositionUsable(double distance_m, double bearing_rad, const UserLimits& limits);

}  // namespace urgr
