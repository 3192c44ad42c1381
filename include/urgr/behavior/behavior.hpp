// The behaviour layer: recognized gestures in, a robot-neutral MotionIntent out, at every tick.
// ROS-free: the node feeds it observations and the clock, and streams what update() returns through the
// robot adapter (robot_adapter.hpp), which makes the robot's command inside the robot's own ranges.
//
// Safety rules it enforces:
// - only confident, stable gestures act: confidence >= threshold, k of the last n frames agree, and a
//   gesture must be released (absent for release_frames frames) before it can trigger again; the k
//   frames are one user's (GestureStamped.user_id): another identity starts the count anew;
//   with recognition.require_onset, a gesture acts for a user only once they were read without it;
// - no observation for gesture_timeout_s: velocity zero, stand, history forgotten (so that after the
//   recognizer comes back nothing moves until a new stable gesture);
// - a gesture whose stamp is older than max_gesture_age_s or ahead of ROS time by more than
//   max_future_stamp_s is no observation (a replayed bag, a camera with a wrong clock, a stalled link);
// - ROS time going backwards (sim time: a bag loop, a restarted simulator) stops the robot and forgets
//   the vote: gestures of the old timeline never combine with the new one;
// - a gesture timeout while nothing moves, and the resume after it, are logged once per
//   kRepeatedGapLogInterval (a recognizer slower than 1 / gesture_timeout_s would log a pair per frame);
// - every motion ends by itself (side step duration, tilt hold, approach max duration);
// - motion needs enable; e-stop and faults disable it and need a new enable; while disabled the robot
//   stands (or stays lying); a stand-up in progress turns back into lying down;
// - an approach needs the user's range and bearing, known and plausible (config.user): without them it
//   never starts, and a frame that shows the user without them ends a running one; a message with an
//   implausible field is a fault (behavior_input.hpp checks every field before it gets here);
// - an approach walks to the user who beckoned: when the recognizer's user becomes someone else (by
//   GestureStamped.user_id), the approach stops instead of turning toward them;
// - after lying down a motion first streams stand up for stand_up_time_s;
// - the robot adapter clamps every command to the robot's ranges (a non-finite value becomes zero).
//
// Pointing side. GestureStamped.arm is the gesturing arm in the user's own terms. The user faces the
// robot's camera, so the user's left hand is on the robot's right (and on the right of the unmirrored
// image). "Move toward the side the user points to" therefore means: arm "left" -> the robot walks to
// its right (vy < 0 in REP-103, y = robot's left); arm "right" -> vy > 0. This assumes the camera looks
// along the robot's +x axis.
//
// Bearing. GestureStamped.bearing follows REP-103 (positive = user to the camera's left); a positive
// yaw rate turns the robot counter-clockwise (to its left), so yaw_rate = yaw_gain * bearing turns
// toward the user.
#pragma once

#include <deque>
#include <limits>
#include <optional>
#include <string>
#include <vector>

#include "urgr/behavior/behavior_config.hpp"
#include "urgr/common/gesture.hpp"
#include "urgr/behavior/motion_intent.hpp"

namespace urgr {

/// GestureObservation::user_id and GestureFilter::push's `user_id` of a frame without a user (or from a
/// recognizer that gives no identities).
constexpr int kNoUser = -1;

/// One recognizer result, as the behaviour layer needs it.
struct GestureObservation {
  Gesture gesture = Gesture::None;
  double confidence = 0.0;
  std::string arm;  // "left", "right" (the user's own), or "" when unknown
  double distance_m = std::numeric_limits<double>::quiet_NaN();   // NaN when unknown
  bool distance_is_upper_bound = false;  // the user is nearer than distance_m (box cut by the frame's edge)
  double bearing_rad = std::numeric_limits<double>::quiet_NaN();  // NaN when unknown
  int user_id = kNoUser;      // the user's identity (GestureStamped.user_id)
};

/// k-of-n agreement with release hysteresis over the stream of recognized gestures.
class GestureFilter {
 public:
  explicit GestureFilter(const RecognitionParams& params);

  /// Adds one frame. Returns the gesture that triggers on this frame: it just became stable (k of the
  /// last n confident frames) and had been released since it last triggered. `gesture` is the frame's
  /// top class; `user_id` whom it was read on (kNoUser: nobody, or no identities). A frame of another
  /// identity than the last one forgets the votes, so one user's frames never complete another's
  /// gesture. With require_onset a gesture other than NONE triggers only once this user has been read
  /// with another top class for release_frames frames; until then it does not act (and stays armed).
  std::optional<Gesture> push(Gesture gesture, double confidence, int user_id = kNoUser);

  /// The gesture that k of the last n frames agree on, if any (whether or not it may trigger).
  std::optional<Gesture> stable() const;

  /// How many of the last n frames confidently show `gesture`.
  int votes(Gesture gesture) const;

  /// Forgets all frames and the user, and re-arms every gesture.
  void reset();

 private:
  RecognitionParams params_;
  std::deque<std::optional<Gesture>> history_;  // newest at the back; nullopt = not confident
  std::array<bool, kGestureCount> armed_{};
  // The identity the votes (and the onset counts) are about; kNoUser before the first one.
  int user_ = kNoUser;
  // require_onset: the user's read frames since each gesture was last their top class, and whether
  // each gesture has been seen to begin (latched until another user).
  std::array<int, kGestureCount> reads_without_{};
  std::array<bool, kGestureCount> begun_{};
};

/// One logged change of the behaviour (or a trigger that was refused, where from == to).
struct BehaviorTransition {
  double time = 0.0;
  std::string from;
  std::string to;
  std::string cause;
  bool quiet = false;  // a repeat the node does not log: counted in the next logged line of its kind
};

/// Idle gesture timeouts (and their resumes) closer together than this are counted, not logged.
constexpr double kRepeatedGapLogInterval = 10.0;

/// A GestureStamped's header stamp against ROS time at its receipt.
enum class StampVerdict { Fresh, TooOld, FromFuture };

struct StampCheck {
  StampVerdict verdict = StampVerdict::Fresh;
  double age_s = 0.0;  // ROS time at receipt minus the stamp; negative: stamped in the future
};

/// Both arguments are seconds on the ROS clock (sim time when a bag plays with --clock).
StampCheck checkGestureStamp(double stamp, double ros_now, const BehaviorConfig& config);

/// "GestureStamped ignored: stamped 3.20 s ago (max_gesture_age_s 0.50)..." for a log line.
std::string describeStampCheck(const StampCheck& check, const BehaviorConfig& config);

class BehaviorStateMachine {
 public:
  /// `config` must be valid (validateBehaviorConfig); throws urgr::Error otherwise.
  BehaviorStateMachine(const BehaviorConfig& config, double now);

  /// One recognizer result received at `now` (seconds, monotonic), already judged fresh.
  void observe(const GestureObservation& observation, double now);

  /// A GestureStamped with its header `stamp`, received at ROS time `ros_now` and steady time `now`.
  /// Fresh: observed. Too old or from the future: ignored, as if it had never come (so the gesture
  /// timeout stops the robot), and counted for the timeout's log line. Returns the verdict.
  StampCheck observeStamped(const GestureObservation& observation, double stamp, double ros_now, double now);

  /// ROS time `ros_now` at steady time `now`; the node reports it on every tick and message. ROS time
  /// going backwards: zero velocity, stand, vote forgotten, nothing moves until a new stable gesture.
  void observeRosTime(double ros_now, double now);

  /// The enable service. Enabling clears a fault, and is refused while the e-stop is active.
  /// Returns false with `message` saying why when refused.
  bool setEnabled(bool enabled, double now, std::string& message);

  /// The e-stop topic: true stops and disables motion; releasing it does not re-enable.
  void setEstop(bool active, double now);

  /// A fault in the node (exception, bad message): stop, disable, and say why.
  void setFault(const std::string& cause, double now);

  /// Advances timers and the watchdog to `now` and returns what the robot should do now.
  MotionIntent update(double now);

  /// "fault", "estop", "lying_down", "lying", "standing_up", "disabled", "standing", "side_step",
  /// "tilt" or "approach".
  std::string stateName() const;
  const std::string& lastCause() const { return last_cause_; }
  const std::string& lastGesture() const { return last_gesture_; }
  double stateAge(double now) const { return now - state_since_; }
  bool motionEnabled() const { return enabled_; }
  bool estopActive() const { return estop_; }
  const BehaviorConfig& config() const { return config_; }

  /// The transitions since the last call, oldest first (the node logs them).
  std::vector<BehaviorTransition> takeTransitions();

 private:
  enum class Posture { Standing, LyingDown, Lying, StandingUp };
  enum class Activity { Idle, SideStep, Tilt, Approach };

  struct Motion {
    Activity activity = Activity::Idle;
    Gesture gesture = Gesture::None;
    double side = 0.0;  // +1 robot left, -1 robot right (side step only)
    int user_id = kNoUser;  // whose gesture started it: an approach walks to this user and no other
  };

  void trigger(Gesture gesture, const GestureObservation& observation, double now);
  /// An observation of user `user_id` (kNoUser: nobody, or no identities): an approach (or one waiting
  /// for the stand-up) that another identified user started ends.
  void forgetApproachOfAnotherUser(int user_id, double now);
  /// The user is in view but their position is unknown or implausible: forget the last one, and end an
  /// approach (or one waiting for the stand-up) with `why`.
  void forgetUserPosition(double now, const std::string& why);
  void startMotion(const Motion& motion, double now, const std::string& cause);
  void stopMotion(double now, const std::string& cause);
  void disableMotion(double now, const std::string& cause);
  void setPosture(Posture posture, double now);
  void note(double now, const std::string& cause, bool quiet = false);
  void forgetGestures();
  bool userInfoFresh(double now) const;
  /// The last user position is within standoff_m, or nearer than its range says (an upper bound).
  bool userWithinStandoff(double standoff_m) const;
  std::optional<Motion> motionFor(Gesture gesture, const GestureObservation& observation, std::string& why) const;
  MotionIntent motionIntent(double now) const;

  BehaviorConfig config_;
  GestureFilter filter_;
  bool enabled_ = false;
  bool estop_ = false;
  bool fault_ = false;
  double last_fault_logged_ = -std::numeric_limits<double>::infinity();
  int unlogged_faults_ = 0;  // faults while in fault, not logged (throttled)
  Posture posture_ = Posture::Standing;
  double posture_since_ = 0.0;
  Motion motion_;
  double motion_since_ = 0.0;
  std::optional<Motion> pending_;  // waits for the stand-up to finish

  std::optional<double> last_observation_time_;
  bool silent_ = false;  // the watchdog fired and no observation came since
  std::optional<double> last_ros_time_;
  int ignored_since_observation_ = 0;  // stale or future gestures since the last fresh one
  StampCheck last_ignored_;
  // Log throttling of idle timeout/resume pairs (kRepeatedGapLogInterval).
  double last_gap_logged_ = -std::numeric_limits<double>::infinity();
  int unlogged_gaps_ = 0;
  bool gap_quiet_ = false;  // the current silence was not logged, so its resume is not either
  double user_seen_time_ = -1e9;
  double user_distance_ = std::numeric_limits<double>::quiet_NaN();
  bool user_distance_is_upper_bound_ = false;
  double user_bearing_ = std::numeric_limits<double>::quiet_NaN();
  std::deque<std::string> recent_pointing_arms_;  // arms of the last n frames ("" when not pointing)

  std::string last_state_name_;
  std::string last_cause_;
  std::string last_gesture_;
  double state_since_ = 0.0;
  std::vector<BehaviorTransition> transitions_;
};

}  // namespace urgr
