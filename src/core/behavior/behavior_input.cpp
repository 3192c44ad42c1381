#include "urgr/behavior/behavior_input.hpp"

#include <algorithm>
#include <cctype>
#include <cmath>
#include <sstream>

namespace urgr {
namespace {

std::string number(double value) {
  std::ostringstream out;
  out << value;
  return out.str();
}

std::string lower(std::string text) {
  std::transform(text.begin(), text.end(), text.begin(), [](unsigned char c) { return std::tolower(c); });
  return text;
}

GestureMessageCheck failure(std::string field, std::string problem) {
  GestureMessageCheck check;
  check.field = std::move(field);
  check.problem = std::move(problem);
  return check;
}

bool isProbability(double value) { return std::isfinite(value) && value >= 0.0 && value <= 1.0; }

bool plausibleRange(double distance_m, const UserLimits& limits) {
  return std::isfinite(distance_m) && distance_m > 0.0 && distance_m <= limits.max_range_m;
}

bool plausibleBearing(double bearing_rad, const UserLimits& limits) {
  return std::isfinite(bearing_rad) && std::abs(bearing_rad) <= limits.max_bearing_rad;
}

}  // namespace

std::string GestureMessageCheck::describe() const {
  if (ok()) return std::string();
  return "bad GestureStamped: '" + field + "' " + problem;
}

bool userPositionUsable(double distance_m, double bearing_rad, const UserLimits& limits) {
  return plausibleRange(distance_m, limits) && plausibleBearing(bearing_rad, limits);
}

GestureMessageCheck checkGestureMessage(const GestureMessage& message, const BehaviorConfig& config) {
  const auto gesture = gestureFromId(message.gesture);
  if (!gesture) return failure("gesture", "= " + std::to_string(message.gesture) + " is not a gesture id (0..5)");
  if (!message.gesture_name.empty()) {
    const auto named = gestureFromName(message.gesture_name);
    if (named != gesture) {
      return failure("gesture_name", "= '" + message.gesture_name + "' does not name gesture id " +
                                         std::to_string(message.gesture) + " ('" +
                                         std::string(gestureName(*gesture)) + "')");
    }
  }
  if (!isProbability(message.confidence)) {
    return failure("confidence", "= " + number(message.confidence) + " is not a probability in [0, 1]");
  }
  if (message.probabilities.empty() && message.confidence > 0.0) {
    // The message's contract: empty only when no classifier ran, and then the confidence is 0.
    return failure("probabilities", "is empty while 'confidence' = " + number(message.confidence) +
                                        ": a classified gesture carries one probability per class");
  }
  if (!message.probabilities.empty()) {
    if (message.probabilities.size() != kGestureCount) {
      return failure("probabilities", "has " + std::to_string(message.probabilities.size()) + " values: it must be empty or hold one per class (" +
                                          std::to_string(kGestureCount) + ")");
    }
    for (std::size_t i = 0; i < message.probabilities.size(); ++i) {
      if (!isProbability(message.probabilities[i])) {
        return failure("probabilities", "[" + std::to_string(i) + "] = " + number(message.probabilities[i]) +
                                            " is not a probability in [0, 1]");
      }
    }
  }
  const std::string arm = lower(message.arm);
  if (!arm.empty() && arm != "left" && arm != "right") {
    return failure("arm", "= '" + message.arm + "' is not \"left\", \"right\" or \"\"");
  }

  GestureObservation observation;
  observation.gesture = *gesture;
  observation.confidence = message.confidence;
  observation.arm = arm;
  if (message.user_found) {
    const UserLimits& limits = config.user;
    // NaN is the message's "unknown" (no camera_info, say): allowed, and no motion that needs it starts.
    if (!std::isnan(message.distance_m) && !plausibleRange(message.distance_m, limits)) {
      return failure("distance", "= " + number(message.distance_m) + " m is outside the plausible range (0, " +
                                     number(limits.max_range_m) + "] m (user.max_range_m); NaN means unknown");
    }
    if (!std::isnan(message.bearing_rad) && !plausibleBearing(message.bearing_rad, limits)) {
      return failure("bearing", "= " + number(message.bearing_rad) + " rad is outside the plausible [-" +
                                    number(limits.max_bearing_rad) + ", " + number(limits.max_bearing_rad) +
                                    "] rad (user.max_bearing_rad); NaN means unknown");
    }
    observation.user_id = message.user_id >= 0 ? message.user_id : kNoUser;
    observation.distance_m = message.distance_m;
    observation.distance_is_upper_bound = message.distance_is_upper_bound && std::isfinite(message.distance_m);
    observation.bearing_rad = message.bearing_rad;
  }
  GestureMessageCheck check;
  check.observation = observation;
  return check;
}

}  // namespace urgr
