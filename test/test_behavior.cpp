// The behaviour state machine and its gesture filter, driven with a synthetic clock.
#include <gtest/gtest.h>

#include <cmath>
#include <random>

#include "urgr/behavior.hpp"
#include "urgr/error.hpp"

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

  double now = 0.0;
  BehaviorStateMachine machine;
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
        last = machine.update(now);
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

TEST(Behavior, ApproachNeverWalksForwardWithoutADistance) {
  Driver d;
  const Go1Command c = d.hold(obs(Gesture::Beckoning, 0.95, "", std::nan(""), 0.1), 1.0);
  EXPECT_EQ(d.machine.stateName(), "approach");
  EXPECT_EQ(c.vx, 0.0);
  EXPECT_GT(c.yaw_speed, 0.0);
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
  EXPECT_GT(d.machine.update(last_observation + timeout - 0.005).vx, 0.0);
  const Go1Command c = d.machine.update(last_observation + timeout);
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
    EXPECT_FALSE(d.machine.update(d.now).hasVelocity());
  }
  d.now += kFrame;
  d.machine.observe(obs(Gesture::Beckoning, 0.95, "", 20.0, 0.0), d.now);
  EXPECT_GT(d.machine.update(d.now).vx, 0.0) << "a new stable gesture moves it again";
}

TEST(Behavior, EstopStopsAndNeedsAnExplicitEnable) {
  Driver d;
  d.hold(obs(Gesture::Beckoning, 0.95, "", 20.0, 0.0), 0.5);
  d.machine.setEstop(true, d.now);
  EXPECT_FALSE(d.machine.update(d.now).hasVelocity());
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
  EXPECT_FALSE(d.machine.update(d.now).hasVelocity());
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
  EXPECT_EQ(d.machine.update(d.now).mode, Go1Mode::StandDown);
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
