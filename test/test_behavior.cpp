// The behaviour state machine and its gesture filter, driven with a synthetic clock. The machine's
// intents go through the Go1 adapter, as on the robot, so that the Go1 commands are checked as before.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <random>

#include "urgr/behavior/behavior.hpp"
#include "urgr/common/error.hpp"
#include "urgr/behavior/go1_adapter.hpp"

namespace urgr {
namespace {

constexpr double kFrame = 1.0 / 30.0;  // recognizer period used by these tests
constexpr double kTick = 0.02;         // command stream period (50 Hz)

GestureObservation obs(Gesture gesture, double confidence = 0.95, std::string arm = "",
                       double distance = std::nan(""), double bearing = std::nan("")) {
  GestureObservation o;
  o.gesture = gesture;
  o.confidence = confidence;
  o.arm = std::move(arm);
  o.distance_m = distance;
  o.bearing_rad = bearing;
  return o;
}

// Drives the machine like the node does: observations at kFrame, update() at kTick.
class Driver {
 public:
  explicit Driver(BehaviorConfig config = enabledConfig()) : machine(config, 0.0) {}

  static BehaviorConfig enabledConfig() {
    BehaviorConfig c = defaultBehaviorConfig();
    c.start_enabled = true;
    return c;
  }

  // Feeds `observation` for `seconds`, returning the last command.
  Go1Command hold(const GestureObservation& observation, double seconds) { return run(seconds, &observation); }
  // Lets time pass without observations.
  Go1Command silence(double seconds) { return run(seconds, nullptr); }

  /// update() at `t` as the Go1 command the node would stream.
  Go1Command command(double t) { return go1.go1Command(machine.update(t)); }

  double now = 0.0;
  BehaviorStateMachine machine;
  Go1Adapter go1;
  double max_abs_velocity = 0.0;  // over everything run so far
  double last_observation_time = -1.0;
  Go1Command last;

 private:
  Go1Command run(double seconds, const GestureObservation* observation) {
    const double end = now + seconds;
    while (now + 1e-9 < end) {
      now += 0.002;
      if (observation && std::fmod(now + 1e-9, kFrame) < 0.002) {
        machine.observe(*observation, now);
        last_observation_time = now;
      }
      if (std::fmod(now + 1e-9, kTick) < 0.002) {
        last = command(now);
        max_abs_velocity = std::max({max_abs_velocity, std::fabs(last.vx), std::fabs(last.vy),
                                     std::fabs(last.yaw_speed)});
      }
    }
    return last;
  }
};

// ------------------------------------------------------------------------------------ GestureFilter

TEST(GestureFilter, TriggersOnTheKthAgreeingFrameOnly) {
  RecognitionParams p;  // k = 4 of n = 5
  GestureFilter filter(p);
  EXPECT_FALSE(filter.push(Gesture::Pointing, 0.9));
  EXPECT_FALSE(filter.push(Gesture::Pointing, 0.9));
  EXPECT_FALSE(filter.push(Gesture::Pointing, 0.9));
  EXPECT_EQ(filter.push(Gesture::Pointing, 0.9), Gesture::Pointing);
  EXPECT_FALSE(filter.push(Gesture::Pointing, 0.9)) << "held gestures trigger once";
}

TEST(GestureFilter, ConfidenceJustUnderThresholdNeverCounts) {
  RecognitionParams p;
  GestureFilter filter(p);
  for (int i = 0; i < 100; ++i) {
    EXPECT_FALSE(filter.push(Gesture::Beckoning, std::nextafter(p.confidence_threshold, 0.0)));
  }
  EXPECT_EQ(filter.votes(Gesture::Beckoning), 0);
  EXPECT_FALSE(filter.push(Gesture::Beckoning, std::nan("")));
}

TEST(GestureFilter, NeedsReleaseBeforeRetriggering) {
  RecognitionParams p;  // release_frames = 3
  GestureFilter filter(p);
  int triggers = 0;
  for (int i = 0; i < 10; ++i) triggers += filter.push(Gesture::Stop, 0.9).has_value();
  EXPECT_EQ(triggers, 1);
  // Two frames away is not a release...
  filter.push(Gesture::None, 0.9);
  filter.push(Gesture::None, 0.9);
  for (int i = 0; i < 5; ++i) triggers += filter.push(Gesture::Stop, 0.9).has_value();
  EXPECT_EQ(triggers, 1);
  // ...three are.
  for (int i = 0; i < 3; ++i) filter.push(Gesture::None, 0.9);
  for (int i = 0; i < 5; ++i) triggers += filter.push(Gesture::Stop, 0.9).has_value();
  EXPECT_EQ(triggers, 2);
}

TEST(GestureFilter, LongWindowShortReleaseDoesNotRetriggerAtOnce) {
  RecognitionParams p;
  p.agreement_k = 5;
  p.agreement_n = 9;
  p.release_frames = 1;
  GestureFilter filter(p);
  int triggers = 0;
  for (int i = 0; i < 9; ++i) triggers += filter.push(Gesture::Pointing, 0.9).has_value();
  triggers += filter.push(Gesture::None, 0.9).has_value();
  triggers += filter.push(Gesture::Pointing, 0.9).has_value();
  EXPECT_EQ(triggers, 1) << "still stable in the 9-frame window: not released";
}

TEST(GestureFilter, FlickerNeverTriggers) {
  RecognitionParams p;
  GestureFilter filter(p);
  std::mt19937 rng(7);
  std::uniform_int_distribution<int> pick(0, static_cast<int>(kGestureCount) - 1);
  int previous = -1;
  for (int i = 0; i < 3000; ++i) {
    int id = pick(rng);
    while (id == previous) id = pick(rng);  // flicker: the class changes on every frame
    previous = id;
    ASSERT_FALSE(filter.push(*gestureFromId(id), 0.99)) << "frame " << i;
  }
}

// The k agreeing frames are one user's: a handover (or the tracker's new identity for a lost user) in
// mid-gesture starts the count anew; frames without identities count together as before.
TEST(GestureFilter, VotesOfOneUserNeverCompleteAnothersGesture) {
  GestureFilter filter(RecognitionParams{});  // k = 4 of n = 5
  for (int i = 0; i < 3; ++i) EXPECT_FALSE(filter.push(Gesture::Stop, 0.9, 1));
  EXPECT_FALSE(filter.push(Gesture::None, 0.0, kNoUser)) << "a frame without a user keeps the votes";
  for (int i = 0; i < 3; ++i) EXPECT_FALSE(filter.push(Gesture::Stop, 0.9, 2)) << "user 2's frame " << i;
  EXPECT_EQ(filter.push(Gesture::Stop, 0.9, 2), Gesture::Stop) << "user 2's own 4th frame";

  GestureFilter same(RecognitionParams{});
  for (int i = 0; i < 3; ++i) EXPECT_FALSE(same.push(Gesture::Stop, 0.9, 1));
  EXPECT_EQ(same.push(Gesture::Stop, 0.9, 1), Gesture::Stop) << "one user: the 4th frame, as without identities";
}

// The onset rule: a gesture acts for a user only once that user was read without it (release_frames
// of their frames whose top class was another), whatever was read before they appeared.
RecognitionParams onsetParams() {
  RecognitionParams p;  // k = 4 of n = 5, release_frames = 3
  p.require_onset = true;
  return p;
}

// Triggers of a gesture other than NONE (the ones that can move the robot).
int triggersOf(GestureFilter& filter, int frames, Gesture gesture, int user, double confidence = 0.9) {
  int triggers = 0;
  for (int i = 0; i < frames; ++i) {
    const auto fired = filter.push(gesture, confidence, user);
    triggers += fired && *fired != Gesture::None;
  }
  return triggers;
}

TEST(GestureFilter, WithRequireOnsetAGestureReadFromTheFirstLookNeverActs) {
  GestureFilter onset(onsetParams());
  EXPECT_EQ(triggersOf(onset, 100, Gesture::Beckoning, 0), 0) << "a still object read as beckoning";
  GestureFilter plain(RecognitionParams{});
  EXPECT_EQ(triggersOf(plain, 100, Gesture::Beckoning, 0), 1) << "the rule is off by default";
}

TEST(GestureFilter, WithRequireOnsetAGestureActsOnceItsUserWasReadWithoutIt) {
  GestureFilter filter(onsetParams());
  EXPECT_EQ(triggersOf(filter, 2, Gesture::None, 0), 0);
  EXPECT_EQ(triggersOf(filter, 10, Gesture::Stop, 0), 0) << "two frames without it are not an onset";
  EXPECT_EQ(triggersOf(filter, 3, Gesture::None, 0), 0);
  EXPECT_EQ(triggersOf(filter, 10, Gesture::Stop, 0), 1) << "three are";
  GestureFilter other(onsetParams());
  EXPECT_EQ(triggersOf(other, 3, Gesture::Pointing, 0), 0);
  EXPECT_EQ(triggersOf(other, 10, Gesture::Stop, 0), 1) << "another gesture before it is an onset too";
}

TEST(GestureFilter, WithRequireOnsetAWeakReadOfTheGestureIsNotAReadWithoutIt) {
  GestureFilter filter(onsetParams());
  EXPECT_EQ(triggersOf(filter, 5, Gesture::Beckoning, 0, 0.5), 0) << "top class, under the threshold";
  EXPECT_EQ(triggersOf(filter, 10, Gesture::Beckoning, 0), 0) << "the weak frames showed it all along";
}

TEST(GestureFilter, WithRequireOnsetFramesWithoutAUserAreNoOnsetAndANewUserStartsAgain) {
  GestureFilter filter(onsetParams());
  EXPECT_EQ(triggersOf(filter, 5, Gesture::None, kNoUser), 0) << "nobody read: no onset for anyone";
  EXPECT_EQ(triggersOf(filter, 10, Gesture::ThumbsUp, 0), 0);
  EXPECT_EQ(triggersOf(filter, 3, Gesture::None, 0), 0);
  EXPECT_EQ(triggersOf(filter, 4, Gesture::None, 1), 0) << "user 1 seen without a gesture...";
  EXPECT_EQ(triggersOf(filter, 10, Gesture::ThumbsUp, 2), 0) << "...is not user 2";
  EXPECT_EQ(triggersOf(filter, 5, Gesture::None, kNoUser), 0);
  EXPECT_EQ(triggersOf(filter, 10, Gesture::ThumbsUp, 2), 0) << "user 2 lost and found still holds it";
  EXPECT_EQ(triggersOf(filter, 3, Gesture::None, 2), 0);
  EXPECT_EQ(triggersOf(filter, 10, Gesture::ThumbsUp, 2), 1);
  filter.reset();
  EXPECT_EQ(triggersOf(filter, 10, Gesture::Stop, 2), 0) << "reset forgets the onsets too";
}

// ---------------------------------------------------------------------------- BehaviorStateMachine

TEST(Behavior, StartsDisabledAndIgnoresGestures) {
  Driver d(defaultBehaviorConfig());
  EXPECT_EQ(d.machine.stateName(), "disabled");
  const Go1Command c = d.hold(obs(Gesture::Beckoning, 0.95, "", 10.0, 0.0), 2.0);
  EXPECT_EQ(d.max_abs_velocity, 0.0);
  EXPECT_EQ(c.mode, Go1Mode::Idle);
  bool logged = false;
  for (const auto& t : d.machine.takeTransitions()) {
    logged |= t.cause.find("ignored: motion disabled") != std::string::npos;
  }
  EXPECT_TRUE(logged);
}

TEST(Behavior, EnableThenStableGestureActs) {
  Driver d(defaultBehaviorConfig());
  std::string message;
  ASSERT_TRUE(d.machine.setEnabled(true, d.now, message));
  const Go1Command c = d.hold(obs(Gesture::Beckoning, 0.95, "", 10.0, 0.0), 0.5);
  EXPECT_EQ(d.machine.stateName(), "approach");
  EXPECT_EQ(c.mode, Go1Mode::Walk);
  EXPECT_GT(c.vx, 0.2);
}

TEST(Behavior, WithRequireOnsetAGestureHeldFromTheFirstLookNeverMoves) {
  BehaviorConfig config = Driver::enabledConfig();
  config.recognition.require_onset = true;
  Driver d(config);
  GestureObservation beckoning = obs(Gesture::Beckoning, 0.95, "", 10.0, 0.0);
  beckoning.user_id = 4;
  d.hold(beckoning, 2.0);
  EXPECT_EQ(d.max_abs_velocity, 0.0) << "never seen to begin";
  GestureObservation none = obs(Gesture::None, 0.95, "", 10.0, 0.0);
  none.user_id = 4;
  d.hold(none, 0.2);
  const Go1Command c = d.hold(beckoning, 0.5);
  EXPECT_EQ(d.machine.stateName(), "approach");
  EXPECT_GT(c.vx, 0.2);
}

TEST(Behavior, PointingWithTheUsersLeftArmMovesTheRobotRight) {
  Driver d;
  const Go1Command c = d.hold(obs(Gesture::Pointing, 0.95, "left"), 0.5);
  EXPECT_EQ(d.machine.stateName(), "side_step");
  EXPECT_EQ(c.mode, Go1Mode::Walk);
  EXPECT_LT(c.vy, 0.0) << "user's left = robot's right = -y (REP-103)";
  EXPECT_EQ(c.vx, 0.0);
}

TEST(Behavior, PointingWithTheUsersRightArmMovesTheRobotLeft) {
  Driver d;
  const Go1Command c = d.hold(obs(Gesture::Pointing, 0.95, "right"), 0.5);
  EXPECT_GT(c.vy, 0.0);
}

TEST(Behavior, UnknownArmUsesTheConfiguredSide) {
  {
    Driver d;
    EXPECT_GT(d.hold(obs(Gesture::Pointing), 0.5).vy, 0.0) << "default: robot_left";
  }
  {
    BehaviorConfig c = Driver::enabledConfig();
    c.response(Gesture::Pointing).side_step.unknown_arm = UnknownArmSide::RobotRight;
    Driver d(c);
    EXPECT_LT(d.hold(obs(Gesture::Pointing), 0.5).vy, 0.0);
  }
  {
    BehaviorConfig c = Driver::enabledConfig();
    c.response(Gesture::Pointing).side_step.unknown_arm = UnknownArmSide::Ignore;
    Driver d(c);
    d.hold(obs(Gesture::Pointing), 1.0);
    EXPECT_EQ(d.max_abs_velocity, 0.0);
  }
}

TEST(Behavior, SideStepEndsAfterItsDurationAndDoesNotRetriggerWhileHeld) {
  Driver d;
  const double duration = d.machine.config().response(Gesture::Pointing).side_step.duration_s;
  d.hold(obs(Gesture::Pointing, 0.95, "right"), 0.2);
  EXPECT_EQ(d.machine.stateName(), "side_step");
  d.hold(obs(Gesture::Pointing, 0.95, "right"), duration);
  EXPECT_EQ(d.machine.stateName(), "standing");
  EXPECT_EQ(d.hold(obs(Gesture::Pointing, 0.95, "right"), 3.0).vy, 0.0) << "held: no retrigger";
  d.hold(obs(Gesture::None), 0.2);  // release
  EXPECT_GT(d.hold(obs(Gesture::Pointing, 0.95, "right"), 0.3).vy, 0.0);
}

TEST(Behavior, ApproachTurnsTowardTheUserAndStopsAtStandoff) {
  Driver d;
  const ApproachParams& a = d.machine.config().response(Gesture::Beckoning).approach;
  Go1Command c = d.hold(obs(Gesture::Beckoning, 0.95, "", 10.0, 0.3), 0.5);
  EXPECT_GT(c.yaw_speed, 0.0) << "user to the camera's left: turn left (CCW)";
  EXPECT_NEAR(c.yaw_speed, std::min(a.yaw_gain * 0.3, a.max_yaw_speed), 1e-6);
  EXPECT_NEAR(c.vx, a.speed_mps * std::cos(0.3), 1e-6);
  c = d.hold(obs(Gesture::None, 0.95, "", 8.0, -0.2), 0.3);  // NONE keeps the behaviour
  EXPECT_LT(c.yaw_speed, 0.0);
  EXPECT_GT(c.vx, 0.0);
  c = d.hold(obs(Gesture::None, 0.95, "", a.standoff_m - 0.01, 0.0), 0.1);
  EXPECT_EQ(d.machine.stateName(), "standing");
  EXPECT_EQ(c.vx, 0.0);
  EXPECT_EQ(c.mode, Go1Mode::Idle);
  EXPECT_NE(d.machine.lastCause().find("standoff"), std::string::npos) << d.machine.lastCause();
}

GestureObservation cutByTheFrameEdge(GestureObservation observation) {
  observation.distance_is_upper_bound = true;
  return observation;
}

// Close to a low camera the user's box is cut by the image's top edge and its height stops shrinking:
// the range read from it stays above the standoff while the robot walks into the person. A range that
// is only an upper bound ends the approach and never drives the robot forward.
TEST(Behavior, AnApproachEndsWhenTheUsersRangeIsOnlyAnUpperBound) {
  Driver d;
  const ApproachParams& a = d.machine.config().response(Gesture::Beckoning).approach;
  Go1Command c = d.hold(obs(Gesture::Beckoning, 0.95, "", 6.0, 0.0), 0.5);
  ASSERT_EQ(d.machine.stateName(), "approach");
  ASSERT_GT(c.vx, 0.0);
  c = d.hold(cutByTheFrameEdge(obs(Gesture::None, 0.95, "", a.standoff_m + 0.4, 0.0)), 0.1);
  EXPECT_EQ(d.machine.stateName(), "standing");
  EXPECT_EQ(c.vx, 0.0);
  EXPECT_NE(d.machine.lastCause().find("nearer than"), std::string::npos) << d.machine.lastCause();
  // A beckoning whose range is an upper bound from the start does not move the robot either.
  Driver fresh;
  fresh.hold(cutByTheFrameEdge(obs(Gesture::Beckoning, 0.95, "", a.standoff_m + 1.0, 0.3)), 1.0);
  EXPECT_EQ(fresh.max_abs_velocity, 0.0);
  // Whole in view again at the same range: an approach walks as before.
  Driver whole;
  EXPECT_GT(whole.hold(obs(Gesture::Beckoning, 0.95, "", a.standoff_m + 1.0, 0.0), 0.5).vx, 0.0);
}

GestureObservation of(int user_id, GestureObservation observation) {
  observation.user_id = user_id;
  return observation;
}

// The approach walks to the user who beckoned: when the recognizer's user becomes someone else (a
// handover, or a bystander taken for the user after the user was lost), it stops instead of turning
// toward them. Without identities (kNoUser, as every other test here) it follows whoever is the user.
TEST(Behavior, AnApproachStopsWhenTheRecognizersUserBecomesSomeoneElse) {
  Driver d;
  Go1Command c = d.hold(of(1, obs(Gesture::Beckoning, 0.95, "", 10.0, 0.0)), 0.5);
  ASSERT_EQ(d.machine.stateName(), "approach");
  c = d.hold(of(1, obs(Gesture::None, 0.95, "", 9.0, 0.2)), 0.3);
  EXPECT_EQ(d.machine.stateName(), "approach") << "the same user, moved";
  EXPECT_GT(c.yaw_speed, 0.0);
  c = d.hold(of(2, obs(Gesture::None, 0.95, "", 6.0, -0.6)), 0.3);
  EXPECT_EQ(d.machine.stateName(), "standing");
  EXPECT_EQ(c.vx, 0.0);
  EXPECT_EQ(c.yaw_speed, 0.0) << "never a turn toward #2";
  EXPECT_NE(d.machine.lastCause().find("now #2, not #1 who beckoned"), std::string::npos) << d.machine.lastCause();

  Driver unplaced;  // the other user without a position (no camera_info) is still someone else
  unplaced.hold(of(1, obs(Gesture::Beckoning, 0.95, "", 10.0, 0.0)), 0.5);
  unplaced.hold(of(2, obs(Gesture::None)), 0.3);
  EXPECT_EQ(unplaced.machine.stateName(), "standing");

  Driver anonymous;
  anonymous.hold(obs(Gesture::Beckoning, 0.95, "", 10.0, 0.0), 0.5);
  anonymous.hold(of(2, obs(Gesture::None, 0.95, "", 6.0, -0.6)), 0.3);
  EXPECT_EQ(anonymous.machine.stateName(), "approach") << "a beckoning without an identity binds to nobody";
}

TEST(Behavior, AnApproachWaitingForTheStandUpIsDroppedWhenTheUserBecomesSomeoneElse) {
  Driver d;
  d.hold(obs(Gesture::ThumbsDown), 0.3);
  d.hold(obs(Gesture::None), d.machine.config().lie_down_time_s);
  ASSERT_EQ(d.machine.stateName(), "lying");
  while (d.machine.stateName() != "standing_up" && d.now < 10.0) {
    d.hold(of(1, obs(Gesture::Beckoning, 0.95, "", 10.0, 0.0)), kTick);
  }
  ASSERT_EQ(d.machine.stateName(), "standing_up");
  d.hold(of(3, obs(Gesture::None, 0.95, "", 7.0, 0.4)), d.machine.config().stand_up_time_s + 0.2);
  EXPECT_EQ(d.machine.stateName(), "standing") << "the stand-up finishes; the approach is gone";
  EXPECT_EQ(d.max_abs_velocity, 0.0);
}

// A beckoning from someone already within the standoff (e.g. a false person box filling the frame,
// estimated at ~1.8 m: models/README.md 'The ensemble of two locators') commands no motion at all, not
// even a turn toward them for one tick: the approach ends in the update that would first move.
TEST(Behavior, BeckoningFromWithinTheStandoffNeverMoves) {
  Driver d;
  const ApproachParams& a = d.machine.config().response(Gesture::Beckoning).approach;
  d.hold(obs(Gesture::Beckoning, 0.95, "", a.standoff_m - 0.2, 0.4), 1.0);
  EXPECT_EQ(d.machine.stateName(), "standing");
  EXPECT_EQ(d.max_abs_velocity, 0.0);
  EXPECT_NE(d.machine.lastCause().find("standoff"), std::string::npos) << d.machine.lastCause();
}

TEST(Behavior, ApproachNeverStartsWithoutADistance) {
  Driver d;
  d.hold(obs(Gesture::Beckoning, 0.95, "", std::nan(""), 0.1), 1.0);
  EXPECT_EQ(d.machine.stateName(), "standing");
  EXPECT_EQ(d.max_abs_velocity, 0.0) << "not even a turn: it could not know when to stop";
}

TEST(Behavior, ApproachHasAMaximumDuration) {
  BehaviorConfig config = Driver::enabledConfig();
  config.response(Gesture::Beckoning).approach.max_duration_s = 1.0;
  Driver d(config);
  d.hold(obs(Gesture::Beckoning, 0.95, "", 20.0, 0.0), 0.5);
  EXPECT_EQ(d.machine.stateName(), "approach");
  const Go1Command c = d.hold(obs(Gesture::None, 0.95, "", 20.0, 0.0), 1.0);
  EXPECT_EQ(d.machine.stateName(), "standing");
  EXPECT_EQ(c.vx, 0.0);
}

TEST(Behavior, StopHaltsAMotion) {
  Driver d;
  d.hold(obs(Gesture::Beckoning, 0.95, "", 20.0, 0.0), 0.5);
  ASSERT_EQ(d.machine.stateName(), "approach");
  const Go1Command c = d.hold(obs(Gesture::Stop, 0.95, "", 20.0, 0.0), 0.3);
  EXPECT_EQ(d.machine.stateName(), "standing");
  EXPECT_FALSE(c.hasVelocity());
}

TEST(Behavior, ThumbsUpTiltsForItsHoldTime) {
  Driver d;
  const TiltParams& t = d.machine.config().response(Gesture::ThumbsUp).tilt;
  Go1Command c = d.hold(obs(Gesture::ThumbsUp), 0.3);
  EXPECT_EQ(c.mode, Go1Mode::ForceStand);
  EXPECT_DOUBLE_EQ(c.euler[1], t.pitch_rad);
  EXPECT_FALSE(c.hasVelocity());
  c = d.hold(obs(Gesture::None), t.hold_s);
  EXPECT_EQ(c.mode, Go1Mode::Idle);
  EXPECT_EQ(c.euler[1], 0.0);
}

TEST(Behavior, ThumbsDownLiesDownAndStandsUpBeforeTheNextMotion) {
  Driver d;
  const BehaviorConfig& cfg = d.machine.config();
  Go1Command c = d.hold(obs(Gesture::ThumbsDown), 0.3);
  EXPECT_EQ(c.mode, Go1Mode::StandDown);
  EXPECT_EQ(d.machine.stateName(), "lying_down");
  c = d.hold(obs(Gesture::None), cfg.lie_down_time_s);
  EXPECT_EQ(d.machine.stateName(), "lying");
  EXPECT_EQ(c.mode, Go1Mode::StandDown);

  // A motion gesture while lying: mode 6 with zero velocity for stand_up_time_s, then the motion.
  d.max_abs_velocity = 0.0;
  while (d.machine.stateName() != "standing_up" && d.now < 10.0) d.hold(obs(Gesture::Pointing, 0.95, "right"), kTick);
  ASSERT_EQ(d.machine.stateName(), "standing_up");
  EXPECT_EQ(d.last.mode, Go1Mode::StandUp);
  c = d.hold(obs(Gesture::Pointing, 0.95, "right"), cfg.stand_up_time_s - 2 * kTick);
  EXPECT_EQ(c.mode, Go1Mode::StandUp);
  EXPECT_EQ(d.max_abs_velocity, 0.0) << "no velocity before the stand-up finished";
  c = d.hold(obs(Gesture::Pointing, 0.95, "right"), 3 * kTick);
  EXPECT_EQ(d.machine.stateName(), "side_step");
  EXPECT_GT(c.vy, 0.0);
}

TEST(Behavior, StopWhileLyingKeepsLying) {
  Driver d;
  d.hold(obs(Gesture::ThumbsDown), 0.3);
  d.hold(obs(Gesture::None), 3.0);
  const Go1Command c = d.hold(obs(Gesture::Stop), 1.0);
  EXPECT_EQ(c.mode, Go1Mode::StandDown);
}

TEST(Behavior, WatchdogStopsWithinTheTimeout) {
  Driver d;
  const double timeout = d.machine.config().gesture_timeout_s;
  d.hold(obs(Gesture::Beckoning, 0.95, "", 20.0, 0.0), 1.0);
  ASSERT_GT(d.last.vx, 0.0);
  const double last_observation = d.last_observation_time;
  // Just before the timeout the approach goes on; at the timeout the velocity is zero.
  EXPECT_GT(d.command(last_observation + timeout - 0.005).vx, 0.0);
  const Go1Command c = d.command(last_observation + timeout);
  EXPECT_FALSE(c.hasVelocity());
  EXPECT_EQ(c.mode, Go1Mode::Idle);
  EXPECT_NE(d.machine.lastCause().find("gesture timeout"), std::string::npos);
}

TEST(Behavior, AfterASilenceNothingMovesUntilANewStableGesture) {
  Driver d;
  d.hold(obs(Gesture::Beckoning, 0.95, "", 20.0, 0.0), 1.0);
  d.silence(1.0);
  d.max_abs_velocity = 0.0;
  // The recognizer comes back: fewer than k beckoning frames do not move the robot.
  const int k = d.machine.config().recognition.agreement_k;
  for (int i = 0; i < k - 1; ++i) {
    d.now += kFrame;
    d.machine.observe(obs(Gesture::Beckoning, 0.95, "", 20.0, 0.0), d.now);
    EXPECT_FALSE(d.command(d.now).hasVelocity());
  }
  d.now += kFrame;
  d.machine.observe(obs(Gesture::Beckoning, 0.95, "", 20.0, 0.0), d.now);
  EXPECT_GT(d.command(d.now).vx, 0.0) << "a new stable gesture moves it again";
}

TEST(Behavior, EstopStopsAndNeedsAnExplicitEnable) {
  Driver d;
  d.hold(obs(Gesture::Beckoning, 0.95, "", 20.0, 0.0), 0.5);
  d.machine.setEstop(true, d.now);
  EXPECT_FALSE(d.command(d.now).hasVelocity());
  EXPECT_EQ(d.machine.stateName(), "estop");
  std::string message;
  EXPECT_FALSE(d.machine.setEnabled(true, d.now, message));
  EXPECT_NE(message.find("e-stop"), std::string::npos);
  d.machine.setEstop(false, d.now);
  EXPECT_EQ(d.machine.stateName(), "disabled");
  d.hold(obs(Gesture::None), 0.2);
  d.max_abs_velocity = 0.0;
  d.hold(obs(Gesture::Beckoning, 0.95, "", 20.0, 0.0), 1.0);
  EXPECT_EQ(d.max_abs_velocity, 0.0);
  EXPECT_TRUE(d.machine.setEnabled(true, d.now, message));
  EXPECT_GT(d.hold(obs(Gesture::Beckoning, 0.95, "", 20.0, 0.0), 0.5).vx, 0.0);
}

TEST(Behavior, FaultStopsAndIsClearedByEnable) {
  Driver d;
  d.hold(obs(Gesture::Pointing, 0.95, "left"), 0.5);
  d.machine.setFault("bad GestureStamped: gesture id 9", d.now);
  EXPECT_EQ(d.machine.stateName(), "fault");
  EXPECT_FALSE(d.command(d.now).hasVelocity());
  EXPECT_NE(d.machine.lastCause().find("gesture id 9"), std::string::npos);
  std::string message;
  EXPECT_TRUE(d.machine.setEnabled(true, d.now, message));
  EXPECT_EQ(d.machine.stateName(), "standing");
}

TEST(Behavior, DisablingDuringAStandUpLiesBackDown) {
  Driver d;
  d.hold(obs(Gesture::ThumbsDown), 0.3);
  d.hold(obs(Gesture::None), 3.0);
  d.hold(obs(Gesture::Beckoning, 0.95, "", 20.0, 0.0), 0.3);
  ASSERT_EQ(d.machine.stateName(), "standing_up");
  std::string message;
  d.machine.setEnabled(false, d.now, message);
  EXPECT_EQ(d.command(d.now).mode, Go1Mode::StandDown);
}

TEST(Behavior, EveryTransitionHasACause) {
  Driver d;
  d.hold(obs(Gesture::Pointing, 0.95, "left"), 3.0);
  d.hold(obs(Gesture::ThumbsDown), 3.0);
  d.hold(obs(Gesture::Beckoning, 0.95, "", 5.0, 0.0), 4.0);
  d.silence(1.0);
  const auto transitions = d.machine.takeTransitions();
  ASSERT_GE(transitions.size(), 6u);
  for (const auto& t : transitions) EXPECT_FALSE(t.cause.empty()) << t.from << " -> " << t.to;
}

// ------------------------------------------------------------------------- stamps and ROS time

// Like the node: each gesture carries the stamp of its frame; ROS time runs with the steady clock
// plus `ros_offset` (a bag loop with --clock moves the offset back).
class StampedDriver {
 public:
  explicit StampedDriver(BehaviorConfig config = Driver::enabledConfig()) : machine(config, 0.0) {}

  double rosNow() const { return now + ros_offset; }

  // Frames at kFrame whose stamps are `stamp_offset` away from ROS time, ticks at kTick, for `seconds`.
  void hold(const GestureObservation& observation, double seconds, double stamp_offset = 0.0) {
    run(seconds, &observation, stamp_offset);
  }
  void silence(double seconds) { run(seconds, nullptr, 0.0); }

  /// update() at `t` as the Go1 command the node would stream.
  Go1Command command(double t) { return go1.go1Command(machine.update(t)); }

  double now = 1000.0;
  double ros_offset = 5000.0;
  BehaviorStateMachine machine;
  Go1Adapter go1;
  double first_motion = -1.0;  // steady time of the first tick with a velocity
  double last_fresh = -1.0;    // steady time of the last gesture judged fresh
  Go1Command last;

 private:
  void run(double seconds, const GestureObservation* observation, double stamp_offset) {
    const double end = now + seconds;
    while (now + 1e-9 < end) {
      now += 0.002;
      if (observation && std::fmod(now + 1e-9, kFrame) < 0.002) {
        const StampCheck check = machine.observeStamped(*observation, rosNow() + stamp_offset, rosNow(), now);
        if (check.verdict == StampVerdict::Fresh) last_fresh = now;
      }
      if (std::fmod(now + 1e-9, kTick) < 0.002) {
        machine.observeRosTime(rosNow(), now);
        last = command(now);
        if (last.hasVelocity() && first_motion < 0) first_motion = now;
      }
    }
  }
};

TEST(GestureStamps, JudgedAgainstTheLimits) {
  const BehaviorConfig c = defaultBehaviorConfig();  // max age 0.5 s, 0.1 s into the future
  EXPECT_EQ(checkGestureStamp(100.0, 100.0, c).verdict, StampVerdict::Fresh);
  EXPECT_EQ(checkGestureStamp(99.51, 100.0, c).verdict, StampVerdict::Fresh);
  EXPECT_EQ(checkGestureStamp(99.49, 100.0, c).verdict, StampVerdict::TooOld);
  EXPECT_EQ(checkGestureStamp(100.09, 100.0, c).verdict, StampVerdict::Fresh);
  EXPECT_EQ(checkGestureStamp(100.11, 100.0, c).verdict, StampVerdict::FromFuture);
  EXPECT_EQ(checkGestureStamp(0.0, 1.7e9, c).verdict, StampVerdict::TooOld) << "an unset stamp";
  EXPECT_EQ(checkGestureStamp(1.7e9, 0.0, c).verdict, StampVerdict::FromFuture) << "sim time before /clock";
  EXPECT_EQ(checkGestureStamp(std::nan(""), 100.0, c).verdict, StampVerdict::TooOld);
  EXPECT_NEAR(checkGestureStamp(97.0, 100.0, c).age_s, 3.0, 1e-9);
  EXPECT_NE(describeStampCheck(checkGestureStamp(97.0, 100.0, c), c).find("3.000 s"), std::string::npos);
}

TEST(GestureStamps, StaleGesturesNeverMoveTheRobot) {
  StampedDriver d;
  d.hold(obs(Gesture::Pointing), 3.0, -3600.0);
  EXPECT_LT(d.first_motion, 0.0) << "gestures of 1 h old frames moved the robot";
  d.hold(obs(Gesture::Pointing), 0.5);
  EXPECT_GT(d.first_motion, 0.0) << "the same gestures, now-stamped, move it";
}

TEST(GestureStamps, FutureGesturesNeverMoveTheRobot) {
  StampedDriver d;
  d.hold(obs(Gesture::Pointing), 3.0, 3600.0);
  EXPECT_LT(d.first_motion, 0.0) << "gestures stamped 1 h ahead moved the robot";
  d.hold(obs(Gesture::Pointing), 0.5, 0.05);  // within the clock skew tolerated
  EXPECT_GT(d.first_motion, 0.0);
}

TEST(GestureStamps, StaleGesturesCountAsSilence) {
  StampedDriver d;
  d.hold(obs(Gesture::Pointing, 0.95, "left"), 1.0);
  ASSERT_TRUE(d.last.hasVelocity());
  const double last_fresh = d.last_fresh;
  // The frames keep coming, but from a stalled pipeline: each is 2 s old.
  d.hold(obs(Gesture::Pointing, 0.95, "left"), 1.0, -2.0);
  EXPECT_FALSE(d.last.hasVelocity());
  EXPECT_EQ(d.machine.stateName(), "standing");
  const auto transitions = d.machine.takeTransitions();
  const auto stop = std::find_if(transitions.begin(), transitions.end(),
                                 [](const BehaviorTransition& t) { return t.from == "side_step" && t.to == "standing"; });
  ASSERT_NE(stop, transitions.end());
  EXPECT_LE(stop->time - last_fresh, d.machine.config().gesture_timeout_s + kTick + 1e-6);
  EXPECT_NE(stop->cause.find("ignored"), std::string::npos) << stop->cause;
  EXPECT_NE(stop->cause.find("2.000 s old"), std::string::npos) << stop->cause;
  EXPECT_FALSE(stop->quiet) << "a stop is always logged";
}

TEST(GestureStamps, RosTimeJumpingBackStopsAndNeedsANewStableGesture) {
  BehaviorConfig config = Driver::enabledConfig();
  config.response(Gesture::Pointing).side_step.duration_s = 60.0;
  StampedDriver d(config);
  d.hold(obs(Gesture::Pointing), 1.0);
  ASSERT_TRUE(d.last.hasVelocity());
  d.ros_offset -= 3.0;  // rosbag play --clock --loop: back to the bag's start
  d.machine.observeRosTime(d.rosNow(), d.now);
  EXPECT_FALSE(d.command(d.now).hasVelocity()) << "the jump itself stops the robot";
  EXPECT_NE(d.machine.lastCause().find("ROS time jumped back by 3.000 s"), std::string::npos) << d.machine.lastCause();
  // The new pass: the same gesture, stamped on the new timeline, must become stable again.
  const int k = d.machine.config().recognition.agreement_k;
  for (int i = 0; i < k - 1; ++i) {
    d.now += kFrame;
    d.machine.observeStamped(obs(Gesture::Pointing), d.rosNow(), d.rosNow(), d.now);
    EXPECT_FALSE(d.command(d.now).hasVelocity()) << "frame " << i + 1 << " of the new pass";
  }
  d.now += kFrame;
  d.machine.observeStamped(obs(Gesture::Pointing), d.rosNow(), d.rosNow(), d.now);
  EXPECT_TRUE(d.command(d.now).hasVelocity());
}

TEST(GestureStamps, RosTimeGoingForwardOrStandingStillChangesNothing) {
  BehaviorConfig config = Driver::enabledConfig();
  config.response(Gesture::Pointing).side_step.duration_s = 60.0;
  StampedDriver d(config);
  d.hold(obs(Gesture::Pointing), 1.0);
  d.machine.observeRosTime(d.rosNow(), d.now);  // a paused /clock reports the same time again
  d.ros_offset += 100.0;
  d.hold(obs(Gesture::Pointing), 0.5);
  EXPECT_TRUE(d.last.hasVelocity());
}

TEST(Behavior, SlowGesturesDoNotStormTheLog) {
  // A recognizer at 1 Hz, slower than 1 / gesture_timeout_s: a timeout and a resume per frame.
  Driver d;
  d.machine.takeTransitions();
  int logged = 0, quiet = 0;
  double first_logged_timeout = -1.0;
  for (int second = 0; second < 60; ++second) {
    d.now += 1.0;
    d.machine.observe(obs(Gesture::None), d.now);
    for (double t = 0.02; t < 1.0; t += kTick) d.machine.update(d.now + t);
    for (const auto& t : d.machine.takeTransitions()) {
      (t.quiet ? quiet : logged)++;
      if (!t.quiet && first_logged_timeout < 0 && t.cause.find("gesture timeout") != std::string::npos) {
        first_logged_timeout = t.time;
      }
    }
  }
  EXPECT_NEAR(first_logged_timeout, 1.5, kTick + 1e-6) << "the first timeout is logged at once";
  EXPECT_GE(logged + quiet, 110) << "every timeout and resume is still a transition";
  EXPECT_LE(logged, 2 * static_cast<int>(60 / kRepeatedGapLogInterval) + 2) << logged << " lines in a minute";
  EXPECT_NE(d.machine.lastCause().find("gesture timeout"), std::string::npos);
}

TEST(Behavior, RepeatedTimeoutsAreSummarised) {
  Driver d;
  for (int second = 0; second < 25; ++second) {
    d.now += 1.0;
    d.machine.observe(obs(Gesture::None), d.now);
    for (double t = 0.02; t < 1.0; t += kTick) d.machine.update(d.now + t);
  }
  std::vector<std::string> logged;
  for (const auto& t : d.machine.takeTransitions()) {
    if (!t.quiet && t.cause.find("gesture timeout") != std::string::npos) logged.push_back(t.cause);
  }
  ASSERT_GE(logged.size(), 2u);
  EXPECT_NE(logged[1].find("more timeouts"), std::string::npos) << logged[1];
  EXPECT_NE(logged[1].find("less often than every gesture_timeout_s"), std::string::npos) << logged[1];
}

TEST(BehaviorConfig, ShippedStampLimitsAreTheDefaults) {
  const BehaviorConfig shipped = loadBehaviorConfig(std::string(URGR_SOURCE_DIR) + "/config/behavior.yaml");
  EXPECT_EQ(shipped.max_gesture_age_s, defaultBehaviorConfig().max_gesture_age_s);
  EXPECT_EQ(shipped.max_future_stamp_s, defaultBehaviorConfig().max_future_stamp_s);
}

TEST(BehaviorConfig, StampLimitsAreReadAndChecked) {
  const BehaviorConfig c = parseBehaviorConfig("max_gesture_age_s: 1.5\nmax_future_stamp_s: 0.0\n", "test");
  EXPECT_DOUBLE_EQ(c.max_gesture_age_s, 1.5);
  EXPECT_DOUBLE_EQ(c.max_future_stamp_s, 0.0);
  EXPECT_THROW(parseBehaviorConfig("max_gesture_age_s: 0\n", "test"), Error);
  EXPECT_THROW(parseBehaviorConfig("max_gesture_age_s: -1\n", "test"), Error);
  EXPECT_THROW(parseBehaviorConfig("max_future_stamp_s: -0.1\n", "test"), Error);
  try {
    parseBehaviorConfig("max_future_stamp_s: 20\n", "test.yaml");
    FAIL() << "no error";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("max_future_stamp_s"), std::string::npos) << e.what();
  }
}

TEST(Behavior, InvalidConfigIsRejected) {
  BehaviorConfig config = defaultBehaviorConfig();
  config.response(Gesture::Pointing).side_step.speed_mps = -0.3;
  EXPECT_THROW(BehaviorStateMachine(config, 0.0), Error);
}

TEST(Go1Command, ClampsToGo1RangesAndDropsNaN) {
  Go1Command c;
  c.gait = Go1Gait::Trot;
  c.vx = 3.0;
  c.vy = -2.0;
  c.yaw_speed = std::nan("");
  c.euler = {1.0, -1.0, 0.9};
  c.body_height = -0.5;
  const Go1Command out = clampToGo1Ranges(c);
  EXPECT_DOUBLE_EQ(out.vx, 1.5);
  EXPECT_DOUBLE_EQ(out.vy, -1.0);
  EXPECT_DOUBLE_EQ(out.yaw_speed, 0.0);
  EXPECT_DOUBLE_EQ(out.euler[0], 0.75);
  EXPECT_DOUBLE_EQ(out.euler[1], -0.75);
  EXPECT_DOUBLE_EQ(out.euler[2], 0.6);
  EXPECT_DOUBLE_EQ(out.body_height, -0.13);
  c.gait = Go1Gait::ClimbStair;
  c.yaw_speed = -3.0;
  EXPECT_DOUBLE_EQ(clampToGo1Ranges(c).yaw_speed, -0.7);
}

}  // namespace
}  // namespace urgr
