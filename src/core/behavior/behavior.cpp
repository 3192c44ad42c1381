#include "urgr/behavior/behavior.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>

#include "urgr/behavior/behavior_input.hpp"
#include "urgr/common/error.hpp"

namespace urgr {
namespace {

// The log keeps the newest transitions when nobody collects them (e.g. a test that only steps).
constexpr std::size_t kMaxQueuedTransitions = 1000;

std::string fixed(double value, int decimals = 2) {
  char buffer[64];
  std::snprintf(buffer, sizeof(buffer), "%.*f", decimals, value);
  return buffer;
}

std::string name(Gesture gesture) { return std::string(gestureName(gesture)); }

}  // namespace

// ------------------------------------------------------------------------------------ GestureFilter

GestureFilter::GestureFilter(const RecognitionParams& params) : params_(params) { reset(); }

void GestureFilter::reset() {
  history_.clear();
  armed_.fill(true);
  user_ = kNoUser;
  reads_without_.fill(0);
  begun_.fill(false);
}

int GestureFilter::votes(Gesture gesture) const {
  const std::size_t n = static_cast<std::size_t>(params_.agreement_n);
  const std::size_t start = history_.size() > n ? history_.size() - n : 0;
  return static_cast<int>(std::count(history_.begin() + static_cast<std::ptrdiff_t>(start), history_.end(),
                                     std::optional<Gesture>(gesture)));
}

std::optional<Gesture> GestureFilter::stable() const {
  for (Gesture gesture : kAllGestures) {
    if (votes(gesture) >= params_.agreement_k) return gesture;  // k > n/2: at most one
  }
  return std::nullopt;
}

std::optional<Gesture> GestureFilter::push(Gesture gesture, double confidence, int user_id) {
  if (user_id != kNoUser && user_id != user_) {
    // Someone new (or the tracker's new identity for someone it lost, or a handover): their gesture
    // must be stable on their own frames. Frames without a user since the last one stay: they vote
    // for nothing. Measured free on every clip of models/README.md 'An onset rule'.
    if (user_ != kNoUser) history_.clear();
    user_ = user_id;
    reads_without_.fill(0);
    begun_.fill(false);
  }
  if (params_.require_onset && user_id != kNoUser) {
    // Top class, whatever its confidence: a gesture read weakly is still not read *without* it.
    for (Gesture g : kAllGestures) {
      const auto i = static_cast<std::size_t>(gestureId(g));
      reads_without_[i] = g == gesture ? 0 : std::min(reads_without_[i] + 1, params_.release_frames);
      if (reads_without_[i] >= params_.release_frames) begun_[i] = true;
    }
  }
  const bool confident = std::isfinite(confidence) && confidence >= params_.confidence_threshold;
  history_.push_back(confident ? std::optional<Gesture>(gesture) : std::nullopt);
  const std::size_t capacity =
      static_cast<std::size_t>(std::max(params_.agreement_n, params_.release_frames));
  while (history_.size() > capacity) history_.pop_front();

  // Re-arm a gesture once it has been absent for release_frames frames and is no longer stable
  // (with a short release window and a long agreement window it could otherwise retrigger at once).
  const std::size_t release = static_cast<std::size_t>(params_.release_frames);
  for (Gesture g : kAllGestures) {
    auto& armed = armed_[static_cast<std::size_t>(gestureId(g))];
    if (armed || history_.size() < release) continue;
    const bool absent = std::none_of(history_.end() - static_cast<std::ptrdiff_t>(release), history_.end(),
                                     [g](const std::optional<Gesture>& h) { return h == g; });
    if (absent && votes(g) < params_.agreement_k) armed = true;
  }

  const auto now_stable = stable();
  if (!now_stable) return std::nullopt;
  const auto i = static_cast<std::size_t>(gestureId(*now_stable));
  if (!armed_[i]) return std::nullopt;
  if (params_.require_onset && *now_stable != Gesture::None && !begun_[i]) return std::nullopt;
  armed_[i] = false;
  return now_stable;
}

// ------------------------------------------------------------------------------------- stamps

StampCheck checkGestureStamp(double stamp, double ros_now, const BehaviorConfig& config) {
  StampCheck check;
  check.age_s = ros_now - stamp;
  if (!std::isfinite(check.age_s) || check.age_s > config.max_gesture_age_s) {
    check.verdict = StampVerdict::TooOld;
  } else if (-check.age_s > config.max_future_stamp_s) {
    check.verdict = StampVerdict::FromFuture;
  }
  return check;
}

std::string describeStampCheck(const StampCheck& check, const BehaviorConfig& config) {
  switch (check.verdict) {
    case StampVerdict::TooOld:
      return "GestureStamped ignored: stamped " + fixed(check.age_s, 3) + " s before ROS time now (max_gesture_age_s " +
             fixed(config.max_gesture_age_s) + "): a replayed bag, a camera clock behind, or a slow recognizer";
    case StampVerdict::FromFuture:
      return "GestureStamped ignored: stamped " + fixed(-check.age_s, 3) + " s after ROS time now (max_future_stamp_s " +
             fixed(config.max_future_stamp_s) + "): a camera clock ahead, or ROS time not running (use_sim_time without /clock)";
    case StampVerdict::Fresh:
      break;
  }
  return "GestureStamped fresh: stamped " + fixed(check.age_s, 3) + " s before ROS time now";
}

// ---------------------------------------------------------------------------- BehaviorStateMachine

BehaviorStateMachine::BehaviorStateMachine(const BehaviorConfig& config, double now)
    : config_((validateBehaviorConfig(config, "behaviour config"), config)),
      filter_(config.recognition),
      enabled_(config.start_enabled),
      posture_since_(now),
      state_since_(now) {
  note(now, enabled_ ? "started with motion enabled (start_enabled)"
                     : "started with motion disabled: call the enable service to allow motion");
}

std::string BehaviorStateMachine::stateName() const {
  if (fault_) return "fault";
  if (estop_) return "estop";
  switch (posture_) {
    case Posture::LyingDown: return "lying_down";
    case Posture::Lying: return "lying";
    case Posture::StandingUp: return "standing_up";
    case Posture::Standing: break;
  }
  if (!enabled_) return "disabled";
  switch (motion_.activity) {
    case Activity::SideStep: return "side_step";
    case Activity::Tilt: return "tilt";
    case Activity::Approach: return "approach";
    case Activity::Idle: break;
  }
  return "standing";
}

void BehaviorStateMachine::note(double now, const std::string& cause, bool quiet) {
  const std::string state = stateName();
  if (transitions_.size() >= kMaxQueuedTransitions) transitions_.erase(transitions_.begin());
  transitions_.push_back({now, last_state_name_, state, cause, quiet});
  if (state != last_state_name_) state_since_ = now;
  last_state_name_ = state;
  last_cause_ = cause;
}

std::vector<BehaviorTransition> BehaviorStateMachine::takeTransitions() {
  std::vector<BehaviorTransition> out;
  out.swap(transitions_);
  return out;
}

bool BehaviorStateMachine::userWithinStandoff(double standoff_m) const {
  // A range that is only an upper bound (part of the user out of view) cannot say the user is still
  // beyond the standoff: the box height stops shrinking as the robot closes in, and walking on it would
  // carry the robot into the person.
  return std::isfinite(user_distance_) && (user_distance_ <= standoff_m || user_distance_is_upper_bound_);
}

bool BehaviorStateMachine::userInfoFresh(double now) const {
  return now - user_seen_time_ < config_.gesture_timeout_s;
}

void BehaviorStateMachine::setPosture(Posture posture, double now) {
  posture_ = posture;
  posture_since_ = now;
}

void BehaviorStateMachine::forgetGestures() {
  filter_.reset();
  recent_pointing_arms_.clear();
  pending_.reset();
}

StampCheck BehaviorStateMachine::observeStamped(const GestureObservation& observation, double stamp,
                                                double ros_now, double now) {
  observeRosTime(ros_now, now);
  const StampCheck check = checkGestureStamp(stamp, ros_now, config_);
  if (check.verdict == StampVerdict::Fresh) {
    observe(observation, now);
  } else {
    ++ignored_since_observation_;
    last_ignored_ = check;
  }
  return check;
}

void BehaviorStateMachine::observeRosTime(double ros_now, double now) {
  const std::optional<double> previous = last_ros_time_;
  last_ros_time_ = ros_now;
  if (!previous || ros_now >= *previous) return;
  forgetGestures();
  const std::string cause = "ROS time jumped back by " + fixed(*previous - ros_now, 3) +
                            " s (bag loop or restarted clock): gestures forgotten, nothing moves until a new "
                            "stable gesture";
  if (motion_.activity != Activity::Idle) {
    stopMotion(now, cause + "; zero velocity, stand");
  } else {
    note(now, cause);
  }
}

void BehaviorStateMachine::observe(const GestureObservation& observation, double now) {
  last_observation_time_ = now;
  ignored_since_observation_ = 0;
  if (silent_) {
    silent_ = false;
    note(now, "gestures resumed: nothing moves until a new stable gesture", gap_quiet_);
  }
  forgetApproachOfAnotherUser(observation.user_id, now);
  if (userPositionUsable(observation.distance_m, observation.bearing_rad, config_.user)) {
    user_seen_time_ = now;
    user_distance_ = observation.distance_m;
    user_distance_is_upper_bound_ = observation.distance_is_upper_bound;
    user_bearing_ = observation.bearing_rad;
  } else if (observation.user_id != kNoUser || std::isfinite(observation.distance_m) ||
             std::isfinite(observation.bearing_rad)) {
    // The user is in view but where they are is not known (or not believable): what was known before
    // no longer holds, and an approach must not walk on it.
    forgetUserPosition(now, "approach stopped: the user's range and bearing are not both known and plausible "
                            "(distance " + fixed(observation.distance_m) + " m, bearing " +
                            fixed(observation.bearing_rad) + " rad)");
  }
  const double confidence = std::isfinite(observation.confidence) ? observation.confidence : 0.0;
  const bool confident_pointing =
      observation.gesture == Gesture::Pointing && confidence >= config_.recognition.confidence_threshold;
  recent_pointing_arms_.push_back(confident_pointing ? observation.arm : std::string());
  while (recent_pointing_arms_.size() > static_cast<std::size_t>(config_.recognition.agreement_n)) {
    recent_pointing_arms_.pop_front();
  }
  if (const auto triggered = filter_.push(observation.gesture, confidence, observation.user_id)) {
    trigger(*triggered, observation, now);
  }
}

void BehaviorStateMachine::forgetUserPosition(double now, const std::string& why) {
  user_seen_time_ = -1e9;
  user_distance_ = std::numeric_limits<double>::quiet_NaN();
  user_distance_is_upper_bound_ = false;
  user_bearing_ = std::numeric_limits<double>::quiet_NaN();
  if (pending_ && pending_->activity == Activity::Approach) {
    note(now, why + " (it was waiting for the stand-up)");
    pending_.reset();
  }
  if (motion_.activity == Activity::Approach) stopMotion(now, why);
}

void BehaviorStateMachine::forgetApproachOfAnotherUser(int user_id, double now) {
  const auto another = [user_id](const Motion& m) {
    return m.activity == Activity::Approach && m.user_id != kNoUser && user_id != kNoUser && m.user_id != user_id;
  };
  const auto why = [user_id](const Motion& m) {
    return "approach stopped: the recognizer's user is now #" + std::to_string(user_id) + ", not #" +
           std::to_string(m.user_id) + " who beckoned";
  };
  if (pending_ && another(*pending_)) {
    note(now, why(*pending_) + " (it was waiting for the stand-up)");
    pending_.reset();
  }
  if (another(motion_)) stopMotion(now, why(motion_));
}

std::optional<BehaviorStateMachine::Motion> BehaviorStateMachine::motionFor(
    Gesture gesture, const GestureObservation& observation, std::string& why) const {
  const GestureResponse& response = config_.response(gesture);
  Motion motion;
  motion.gesture = gesture;
  motion.user_id = observation.user_id;
  switch (response.kind) {
    case BehaviorKind::SideStep: {
      motion.activity = Activity::SideStep;
      // The triggering frame may not know the arm while earlier frames of the same hold did.
      std::string arm = observation.arm;
      for (auto it = recent_pointing_arms_.rbegin(); arm.empty() && it != recent_pointing_arms_.rend(); ++it) {
        arm = *it;
      }
      if (arm == "left") {
        motion.side = -1.0;  // the user's left is the robot's right (see behavior.hpp)
      } else if (arm == "right") {
        motion.side = +1.0;
      } else if (response.side_step.unknown_arm == UnknownArmSide::RobotLeft) {
        motion.side = +1.0;
      } else if (response.side_step.unknown_arm == UnknownArmSide::RobotRight) {
        motion.side = -1.0;
      } else {
        why = "the pointing arm is unknown and unknown_arm is 'ignore'";
        return std::nullopt;
      }
      return motion;
    }
    case BehaviorKind::Tilt:
      motion.activity = Activity::Tilt;
      return motion;
    case BehaviorKind::Approach:
      // Where to walk and when to stop come from the range and the bearing: without both, never start.
      if (!userPositionUsable(observation.distance_m, observation.bearing_rad, config_.user)) {
        why = "the user's range and bearing are not both known and plausible (distance " +
              fixed(observation.distance_m) + " m, bearing " + fixed(observation.bearing_rad) + " rad)";
        return std::nullopt;
      }
      motion.activity = Activity::Approach;
      return motion;
    case BehaviorKind::Keep:
    case BehaviorKind::Halt:
    case BehaviorKind::LieDown:
      break;
  }
  why = "not a motion";
  return std::nullopt;
}

void BehaviorStateMachine::trigger(Gesture gesture, const GestureObservation& observation, double now) {
  const GestureResponse& response = config_.response(gesture);
  if (response.kind == BehaviorKind::Keep) return;  // the paper: NONE keeps the current behaviour
  last_gesture_ = name(gesture);
  const std::string what = name(gesture) + " stable (" + std::to_string(filter_.votes(gesture)) + "/" +
                           std::to_string(config_.recognition.agreement_n) + " frames, confidence " +
                           fixed(observation.confidence) + ")";
  if (!enabled_) {
    note(now, what + " ignored: " + (fault_ ? "fault" : estop_ ? "e-stop active" : "motion disabled"));
    return;
  }
  switch (response.kind) {
    case BehaviorKind::Halt:
      pending_.reset();
      if (motion_.activity != Activity::Idle) {
        stopMotion(now, what + ": halt");
      } else {
        note(now, what + ": halt (nothing was moving)");
      }
      return;
    case BehaviorKind::LieDown:
      if (posture_ == Posture::Lying || posture_ == Posture::LyingDown) {
        note(now, what + ": already lying");
        return;
      }
      pending_.reset();
      motion_ = Motion{};
      setPosture(Posture::LyingDown, now);
      note(now, what + ": lying down");
      return;
    case BehaviorKind::SideStep:
    case BehaviorKind::Tilt:
    case BehaviorKind::Approach: {
      std::string why;
      const auto motion = motionFor(gesture, observation, why);
      if (!motion) {
        note(now, what + " ignored: " + why);
        return;
      }
      switch (posture_) {
        case Posture::Standing:
          startMotion(*motion, now, what);
          return;
        case Posture::StandingUp:
          pending_ = motion;
          note(now, what + ": starts when the stand-up finishes");
          return;
        case Posture::Lying:
        case Posture::LyingDown:
          pending_ = motion;
          setPosture(Posture::StandingUp, now);
          note(now, what + ": standing up first");
          return;
      }
      return;
    }
    case BehaviorKind::Keep:
      return;
  }
}

void BehaviorStateMachine::startMotion(const Motion& motion, double now, const std::string& cause) {
  motion_ = motion;
  motion_since_ = now;
  const GestureResponse& r = config_.response(motion.gesture);
  std::string what;
  switch (motion.activity) {
    case Activity::SideStep:
      what = std::string("side step to the robot's ") + (motion.side > 0 ? "left" : "right") + " at " +
             fixed(r.side_step.speed_mps) + " m/s for " + fixed(r.side_step.duration_s, 1) + " s";
      break;
    case Activity::Tilt:
      what = "tilt pitch " + fixed(r.tilt.pitch_rad) + " rad for " + fixed(r.tilt.hold_s, 1) + " s";
      break;
    case Activity::Approach:
      what = "approach at " + fixed(r.approach.speed_mps) + " m/s to " + fixed(r.approach.standoff_m, 1) +
             " m (at most " + fixed(r.approach.max_duration_s, 0) + " s)";
      break;
    case Activity::Idle:
      break;
  }
  note(now, cause + ": " + what);
}

void BehaviorStateMachine::stopMotion(double now, const std::string& cause) {
  motion_ = Motion{};
  note(now, cause);
}

void BehaviorStateMachine::disableMotion(double now, const std::string& cause) {
  enabled_ = false;
  pending_.reset();
  motion_ = Motion{};
  // Half stood up is the one posture that is neither safe nor stable: go back down.
  if (posture_ == Posture::StandingUp) setPosture(Posture::LyingDown, now);
  note(now, cause);
}

bool BehaviorStateMachine::setEnabled(bool enabled, double now, std::string& message) {
  if (enabled) {
    if (estop_) {
      message = "refused: the e-stop is active; release it first";
      return false;
    }
    if (enabled_ && !fault_) {
      message = "motion already enabled";
      return true;
    }
    fault_ = false;
    enabled_ = true;
    filter_.reset();  // a gesture held while disabled must become stable again before it acts
    note(now, "enabled by the enable service");
    message = "motion enabled";
    return true;
  }
  if (!enabled_) {
    message = "motion already disabled";
    return true;
  }
  disableMotion(now, "disabled by the enable service");
  message = "motion disabled";
  return true;
}

void BehaviorStateMachine::setEstop(bool active, double now) {
  if (active && !estop_) {
    estop_ = true;
    disableMotion(now, "e-stop: motion disabled");
  } else if (!active && estop_) {
    estop_ = false;
    note(now, "e-stop released: motion stays disabled until the enable service is called");
  }
}

void BehaviorStateMachine::setFault(const std::string& cause, double now) {
  const std::string full = "fault: " + cause + ": motion disabled until the enable service is called";
  if (fault_) {
    // A sender that keeps sending bad messages gets one line per kRepeatedGapLogInterval, the rest
    // counted into the next one.
    if (last_cause_ == full || now - last_fault_logged_ < kRepeatedGapLogInterval) {
      ++unlogged_faults_;
      return;
    }
    const std::string repeats =
        unlogged_faults_ > 0 ? " (and " + std::to_string(unlogged_faults_) + " more faults since the last line)" : "";
    unlogged_faults_ = 0;
    last_fault_logged_ = now;
    note(now, full + repeats);
    return;
  }
  fault_ = true;
  unlogged_faults_ = 0;
  last_fault_logged_ = now;
  disableMotion(now, full);
}

MotionIntent BehaviorStateMachine::update(double now) {
  if (last_observation_time_ && !silent_ && now - *last_observation_time_ >= config_.gesture_timeout_s) {
    silent_ = true;
    forgetGestures();
    std::string cause = "gesture timeout: no fresh GestureStamped for " + fixed(now - *last_observation_time_) + " s";
    if (ignored_since_observation_ > 0) {
      cause += " (" + std::to_string(ignored_since_observation_) + " ignored; the last one " +
               (last_ignored_.verdict == StampVerdict::FromFuture
                    ? "stamped " + fixed(-last_ignored_.age_s, 3) + " s in the future"
                    : "stamped " + fixed(last_ignored_.age_s, 3) + " s old") +
               ")";
    }
    if (motion_.activity != Activity::Idle) {
      gap_quiet_ = false;
      last_gap_logged_ = now;
      stopMotion(now, cause + ": zero velocity, stand");
    } else if (now - last_gap_logged_ < kRepeatedGapLogInterval) {
      gap_quiet_ = true;
      ++unlogged_gaps_;
      note(now, cause, /*quiet=*/true);
    } else {
      if (unlogged_gaps_ > 0) {
        cause += "; " + std::to_string(unlogged_gaps_) + " more timeouts in the " + fixed(now - last_gap_logged_, 1) +
                 " s before, not logged: gestures come less often than every gesture_timeout_s (" +
                 fixed(config_.gesture_timeout_s) + " s), so none can become stable";
      }
      gap_quiet_ = false;
      unlogged_gaps_ = 0;
      last_gap_logged_ = now;
      note(now, cause);
    }
  }

  if (posture_ == Posture::LyingDown && now - posture_since_ >= config_.lie_down_time_s) {
    setPosture(Posture::Lying, now);
    note(now, "stand down finished");
  }
  if (posture_ == Posture::StandingUp && now - posture_since_ >= config_.stand_up_time_s) {
    setPosture(Posture::Standing, now);
    if (pending_ && enabled_ && pending_->activity == Activity::Approach && !userInfoFresh(now)) {
      note(now, "stand up finished; the approach is dropped: the user's position is no longer known");
      pending_.reset();
    } else if (pending_ && enabled_) {
      const Motion motion = *pending_;
      pending_.reset();
      startMotion(motion, now, "stand up finished, " + name(motion.gesture));
    } else {
      note(now, "stand up finished");
    }
  }

  const double elapsed = now - motion_since_;
  const GestureResponse& r = config_.response(motion_.gesture);
  switch (motion_.activity) {
    case Activity::SideStep:
      if (elapsed >= r.side_step.duration_s) stopMotion(now, "side step finished after " + fixed(elapsed) + " s");
      break;
    case Activity::Tilt:
      if (elapsed >= r.tilt.hold_s) stopMotion(now, "tilt finished after " + fixed(elapsed) + " s");
      break;
    case Activity::Approach:
      if (elapsed >= r.approach.max_duration_s) {
        stopMotion(now, "approach stopped: maximum duration " + fixed(r.approach.max_duration_s, 1) + " s reached");
      } else if (userInfoFresh(now) && userWithinStandoff(r.approach.standoff_m)) {
        stopMotion(now, user_distance_is_upper_bound_
                            ? "approach finished: the user's box is cut by the image's top or bottom edge, so "
                              "they are nearer than the " + fixed(user_distance_) + " m estimated (standoff " +
                              fixed(r.approach.standoff_m) + " m)"
                            : "approach finished: user at " + fixed(user_distance_) + " m <= standoff " +
                              fixed(r.approach.standoff_m) + " m");
      }
      break;
    case Activity::Idle:
      break;
  }
  return motionIntent(now);
}

MotionIntent BehaviorStateMachine::motionIntent(double now) const {
  MotionIntent intent;
  switch (posture_) {
    case Posture::LyingDown:
    case Posture::Lying:
      intent.posture = PostureIntent::LieDown;
      return intent;
    case Posture::StandingUp:
      intent.posture = PostureIntent::StandUp;
      return intent;
    case Posture::Standing:
      break;
  }
  const GestureResponse& r = config_.response(motion_.gesture);
  switch (motion_.activity) {
    case Activity::Idle:
      return intent;
    case Activity::SideStep:
      intent.walk = true;
      intent.velocity.vy = motion_.side * r.side_step.speed_mps;
      return intent;
    case Activity::Tilt:
      intent.posture = PostureIntent::Tilt;
      intent.pitch_rad = r.tilt.pitch_rad;
      return intent;
    case Activity::Approach: {
      intent.walk = true;
      // The user is lost, or where they are is not known: walk in place, never blindly. (observe()
      // only keeps a usable position; checked again here so that no path walks on a NaN.)
      if (!userInfoFresh(now) || !userPositionUsable(user_distance_, user_bearing_, config_.user)) return intent;
      const double bearing = user_bearing_;
      intent.velocity.yaw_rate = std::clamp(r.approach.yaw_gain * bearing, -r.approach.max_yaw_speed,
                                            r.approach.max_yaw_speed);
      if (!userWithinStandoff(r.approach.standoff_m)) {
        // Walk less the more the user is off to the side, none beyond 90 degrees: turn first.
        intent.velocity.vx = r.approach.speed_mps * std::max(0.0, std::cos(bearing));
      }
      return intent;
    }
  }
  return intent;
}

}  // namespace urgr
