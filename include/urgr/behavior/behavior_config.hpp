// Configuration of the behaviour layer: which gesture triggers which behaviour with which parameters,
// how stable a gesture must be, and the safety timings. It is read from YAML text (config/behavior.yaml
// is the default; docs/PARAMETERS.md documents every key) and validated, with the robot's own limits
// checked by the robot adapter it names (robot_adapter.hpp), so that a bad value is an error at start
// that names the key and the value, never a surprise at run time.
#pragma once

#include <array>
#include <map>
#include <string>
#include <string_view>
#include <vector>

#include "urgr/common/gesture.hpp"

namespace urgr {

enum class BehaviorKind {
  Keep,      // change nothing (the paper's response to NONE)
  Halt,      // stop whatever the robot is doing and stand
  SideStep,  // walk sideways toward the pointed side for a time
  Tilt,      // force stand with a pitch for a time
  LieDown,   // stand down (mode 5); the next motion first stands up (mode 6)
  Approach,  // walk toward the user, turning to keep them centred, until the standoff distance
};

/// "keep", "halt", "side_step", "tilt", "lie_down", "approach".
std::string_view behaviorKindName(BehaviorKind kind);

/// Where a side step goes when the recognizer could not tell which arm points.
enum class UnknownArmSide { RobotLeft, RobotRight, Ignore };

struct SideStepParams {
  double speed_mps = 0.3;
  double duration_s = 2.0;
  UnknownArmSide unknown_arm = UnknownArmSide::RobotLeft;
};

struct TiltParams {
  double pitch_rad = 0.3;  // positive pitches the nose down (REP-103, y axis left)
  double hold_s = 2.0;
};

struct ApproachParams {
  double speed_mps = 0.5;
  double standoff_m = 2.0;
  double yaw_gain = 1.0;        // yaw rate = yaw_gain * bearing, rad/s per rad
  double max_yaw_speed = 1.0;   // rad/s
  double max_duration_s = 30.0;
};

/// The response to one gesture: `kind` says which of the parameter blocks applies.
struct GestureResponse {
  BehaviorKind kind = BehaviorKind::Keep;
  SideStepParams side_step;
  TiltParams tilt;
  ApproachParams approach;
};

struct RecognitionParams {
  double confidence_threshold = 0.8;  // a frame counts only with confidence >= this
  int agreement_k = 4;                // a gesture is stable when k of the last n frames agree
  int agreement_n = 5;
  int release_frames = 3;             // frames without the gesture before it can trigger again
  // A gesture acts for a user only once that user has been read without it (another top class, any
  // confidence) for release_frames of their frames: the robot acts on a gesture it saw begin, never on
  // one read from the first look at someone. A still object taken for a person and read as a gesture
  // frame after frame then never acts (models/README.md, 'An onset rule'); the cost is a gesture whose
  // user the tracker lost and found again as someone new while they made it. Off by default.
  bool require_onset = false;
};

/// What a gesture message may say about where the user is. A range or bearing outside these is a fault
/// (behavior_input.hpp): a recognizer that reports it is broken, and an approach on it would walk on
/// for its whole max_duration_s (a 1e9 m range) or away from the user (a bearing behind the camera).
struct UserLimits {
  // The recognizer finds people to ~28 m on a 640x480 webcam; the range from the box height reads a
  // short person ~20 % farther than they are.
  double max_range_m = 40.0;
  // A forward camera sees nobody beside or behind it (a 68 degree webcam: |bearing| <= 0.6 rad).
  double max_bearing_rad = 1.5707963267948966;
};

/// One robot adapter's parameters (robot.<adapter>.<key>: number); the adapter reads and checks them.
using AdapterParams = std::map<std::string, double>;

struct RobotParams {
  std::string adapter = "go1";  // the registry name of the robot adapter (robot_adapter.hpp)
  std::map<std::string, AdapterParams> params;  // by adapter name; absent keys keep the adapter's defaults
};

struct BehaviorConfig {
  double rate_hz = 50.0;            // command stream rate
  bool start_enabled = false;       // motion enabled at start (demos); otherwise call the enable service
  double gesture_timeout_s = 0.5;   // no GestureStamped for this long: zero velocity and stand
  // A GestureStamped is judged by its header stamp (the camera frame's time) against ROS time at
  // receipt: older than max_gesture_age_s, or more than max_future_stamp_s ahead (clock skew between
  // machines), it describes no hand the camera sees now and counts as no gesture at all.
  double max_gesture_age_s = 0.5;
  double max_future_stamp_s = 0.1;
  double lie_down_time_s = 2.0;     // how long mode 5 is streamed before the robot counts as lying
  double stand_up_time_s = 2.0;     // how long mode 6 is streamed before motion may start
  RecognitionParams recognition;
  UserLimits user;
  RobotParams robot;
  std::array<GestureResponse, kGestureCount> responses;  // indexed by gestureId()

  const GestureResponse& response(Gesture gesture) const {
    return responses[static_cast<std::size_t>(gestureId(gesture))];
  }
  GestureResponse& response(Gesture gesture) {
    return responses[static_cast<std::size_t>(gestureId(gesture))];
  }
};

/// The paper's mapping (section 4.8): pointing -> side step, thumbs-up -> tilt, thumbs-down -> lie
/// down, beckoning -> approach, stop -> halt, none -> keep.
BehaviorConfig defaultBehaviorConfig();

/// A key that was renamed: the old name is still read, for one release, with a deprecation note.
struct RenamedKey {
  std::string_view old_key;  // dotted path, as in the YAML ("robot.gait_type")
  std::string_view new_key;
};

/// Every renamed key (docs/PARAMETERS.md lists them). An old name set beside its new one wins: old
/// names come from overrides written for the old release (a launch argument, a node parameter, an
/// override file), which were meant to replace the new key's value.
const std::vector<RenamedKey>& renamedBehaviorKeys();

/// Parses YAML text (keys as in config/behavior.yaml; omitted keys keep their defaults) and validates
/// the result. Throws urgr::Error naming `source`, the key and the value for any malformed YAML,
/// unknown key, wrong type or out-of-range value. A renamed key is read under its new name, with one
/// line in `deprecations` (when given) saying so.
BehaviorConfig parseBehaviorConfig(std::string_view yaml_text, const std::string& source,
                                   std::vector<std::string>* deprecations = nullptr);

/// Reads and parses a YAML file; an unreadable file is an urgr::Error naming it.
BehaviorConfig loadBehaviorConfig(const std::string& path, std::vector<std::string>* deprecations = nullptr);

/// Throws urgr::Error (prefixed with `source`) for the first value outside its allowed range, the
/// robot's limits included (the adapter config.robot names checks them: makeRobotAdapter).
void validateBehaviorConfig(const BehaviorConfig& config, const std::string& source);

}  // namespace urgr
