// What the behaviour layer accepts from a GestureStamped (behavior_input.hpp), and what the state
// machine does with a user position it cannot trust.
#include <gtest/gtest.h>

#include <cmath>
#include <limits>

#include "urgr/behavior/behavior.hpp"
#include "urgr/behavior/behavior_input.hpp"
#include "urgr/common/error.hpp"
#include "urgr/behavior/go1_adapter.hpp"

namespace urgr {
namespace {

constexpr double kInf = std::numeric_limits<double>::infinity();
const double kNaN = std::nan("");

// A message as the recognizer sends it: beckoning, confident, a user 10 m ahead.
GestureMessage beckoning() {
  GestureMessage m;
  m.gesture = 5;
  m.gesture_name = "beckoning";
  m.confidence = 0.95;
  m.probabilities = {0.01, 0.01, 0.01, 0.01, 0.01, 0.95};
  m.user_found = true;
  m.user_id = 1;
  m.distance_m = 10.0;
  m.bearing_rad = 0.1;
  return m;
}

GestureMessageCheck check(const GestureMessage& m) { return checkGestureMessage(m, defaultBehaviorConfig()); }

void expectFault(const GestureMessage& m, const std::string& field) {
  const GestureMessageCheck c = check(m);
  EXPECT_FALSE(c.ok()) << "accepted a bad '" << field << "'";
  EXPECT_EQ(c.field, field) << c.describe();
  EXPECT_NE(c.describe().find("'" + field + "'"), std::string::npos) << c.describe();
}

TEST(BehaviorInput, TheRecognizersMessageIsAccepted) {
  const GestureMessageCheck c = check(beckoning());
  ASSERT_TRUE(c.ok()) << c.describe();
  EXPECT_EQ(c.observation->gesture, Gesture::Beckoning);
  EXPECT_EQ(c.observation->user_id, 1);
  EXPECT_DOUBLE_EQ(c.observation->distance_m, 10.0);
  EXPECT_DOUBLE_EQ(c.observation->bearing_rad, 0.1);
}

TEST(BehaviorInput, GestureNamesAreReadInAnyCaseAndMustMatchTheId) {
  for (const char* name : {"beckoning", "BECKONING", "Beckoning", ""}) {
    GestureMessage m = beckoning();
    m.gesture_name = name;
    EXPECT_TRUE(check(m).ok()) << name << ": " << check(m).describe();
  }
  GestureMessage m = beckoning();
  m.gesture_name = "pointing";
  expectFault(m, "gesture_name");
  m.gesture_name = "wave";
  expectFault(m, "gesture_name");
}

TEST(BehaviorInput, AnUnknownIdOrAConfidenceThatIsNoProbabilityIsAFault) {
  GestureMessage m = beckoning();
  m.gesture = 9;
  m.gesture_name = "";
  expectFault(m, "gesture");
  for (double confidence : {kNaN, -0.1, 1.5, kInf}) {
    m = beckoning();
    m.confidence = confidence;
    expectFault(m, "confidence");
  }
}

TEST(BehaviorInput, ProbabilitiesAreAbsentOrOnePerClassEachAProbability) {
  GestureMessage m = beckoning();
  m.probabilities.clear();
  expectFault(m, "probabilities");  // a confident gesture without its probabilities
  m.gesture = 0;
  m.gesture_name = "none";
  m.confidence = 0.0;
  EXPECT_TRUE(check(m).ok()) << "no classifier ran: empty, with confidence 0";
  m = beckoning();
  for (std::size_t size : {3u, 5u, 7u, 10u}) {
    m.probabilities.assign(size, 0.1);
    expectFault(m, "probabilities");
  }
  for (double bad : {kNaN, -0.01, 1.01, kInf}) {
    m = beckoning();
    m.probabilities[2] = bad;
    expectFault(m, "probabilities");
  }
}

TEST(BehaviorInput, ArmIsLeftRightOrUnknownInAnyCase) {
  GestureMessage m = beckoning();
  m.arm = "LEFT";
  ASSERT_TRUE(check(m).ok());
  EXPECT_EQ(check(m).observation->arm, "left");
  m.arm = "up";
  expectFault(m, "arm");
}

// The outside tester's cases: a NaN bearing is "unknown" (allowed, but no approach on it); an infinite
// or implausible range or bearing is a broken sender.
TEST(BehaviorInput, UnknownPositionIsAllowedAnImplausibleOneIsAFault) {
  GestureMessage m = beckoning();
  m.bearing_rad = kNaN;
  ASSERT_TRUE(check(m).ok());
  EXPECT_TRUE(std::isnan(check(m).observation->bearing_rad));
  m = beckoning();
  m.distance_m = kNaN;
  ASSERT_TRUE(check(m).ok());
  for (double distance : {1e9, kInf, -kInf, -1.0, 0.0, 40.01}) {
    m = beckoning();
    m.distance_m = distance;
    expectFault(m, "distance");
  }
  for (double bearing : {kInf, -kInf, 1.6, -2.0, 3.2}) {
    m = beckoning();
    m.bearing_rad = bearing;
    expectFault(m, "bearing");
  }
  BehaviorConfig narrow = defaultBehaviorConfig();
  narrow.user.max_range_m = 12.0;
  m = beckoning();
  m.distance_m = 12.5;
  EXPECT_EQ(checkGestureMessage(m, narrow).field, "distance");
}

TEST(BehaviorInput, WithoutAUserTheUserFieldsAreNotRead) {
  GestureMessage m = beckoning();
  m.user_found = false;
  m.distance_m = kInf;
  m.bearing_rad = 1e9;
  const GestureMessageCheck c = check(m);
  ASSERT_TRUE(c.ok()) << c.describe();
  EXPECT_TRUE(std::isnan(c.observation->distance_m));
  EXPECT_TRUE(std::isnan(c.observation->bearing_rad));
  EXPECT_EQ(c.observation->user_id, kNoUser);
}

// ----------------------------------------------------------------------- the state machine's side

constexpr double kFrame = 1.0 / 30.0;

struct Session {
  explicit Session(BehaviorConfig config = enabled()) : machine(config, 0.0) {}
  static BehaviorConfig enabled() {
    BehaviorConfig c = defaultBehaviorConfig();
    c.start_enabled = true;
    return c;
  }
  // Observes `o` every frame for `seconds`, updating after each; tracks the largest speed.
  void hold(const GestureObservation& o, double seconds) {
    for (double end = now + seconds; now < end; now += kFrame) {
      machine.observe(o, now);
      const Go1Command c = go1.go1Command(machine.update(now));
      max_speed = std::max({max_speed, std::abs(c.vx), std::abs(c.vy), std::abs(c.yaw_speed)});
      last = c;
    }
  }
  BehaviorStateMachine machine;
  Go1Adapter go1;  // the intents as the Go1 commands the node would stream
  double now = 0.0;
  double max_speed = 0.0;
  Go1Command last;
};

GestureObservation seen(Gesture gesture, double distance, double bearing) {
  GestureObservation o;
  o.gesture = gesture;
  o.confidence = 0.95;
  o.user_id = 1;
  o.distance_m = distance;
  o.bearing_rad = bearing;
  return o;
}

// Before: a beckoning at 10 m with a NaN bearing walked the robot straight ahead at 0.5 m/s.
TEST(BehaviorInput, ABeckoningWithoutABearingNeverStartsAnApproach) {
  Session run;
  run.hold(seen(Gesture::Beckoning, 10.0, kNaN), 1.5);
  EXPECT_EQ(run.machine.stateName(), "standing");
  EXPECT_EQ(run.max_speed, 0.0);
  EXPECT_NE(run.machine.lastCause().find("not both known"), std::string::npos) << run.machine.lastCause();
}

// Before: a 1e9 m range started the approach at 0.5 m/s for its whole 30 s (fed to the state machine
// directly, past the message check, as a replay or a fuzzer does).
TEST(BehaviorInput, AnImplausibleRangeNeverStartsAnApproach) {
  for (double distance : {1e9, kInf, -3.0}) {
    Session run;
    run.hold(seen(Gesture::Beckoning, distance, 0.0), 1.5);
    EXPECT_EQ(run.machine.stateName(), "standing") << distance;
    EXPECT_EQ(run.max_speed, 0.0) << distance;
  }
  Session behind;
  behind.hold(seen(Gesture::Beckoning, 8.0, 3.0), 1.5);
  EXPECT_EQ(behind.max_speed, 0.0) << "a bearing behind the camera";
}

TEST(BehaviorInput, ARunningApproachStopsWhenTheUsersPositionBecomesUnknown) {
  for (const auto& [distance, bearing] : {std::pair{10.0, kNaN}, std::pair{kNaN, 0.2}, std::pair{10.0, kInf},
                                          std::pair{1e9, 0.0}}) {
    Session run;
    run.hold(seen(Gesture::Beckoning, 10.0, 0.1), 0.5);
    ASSERT_EQ(run.machine.stateName(), "approach");
    ASSERT_GT(run.last.vx, 0.0);
    run.max_speed = 0.0;
    run.now += kFrame;
    run.machine.observe(seen(Gesture::None, distance, bearing), run.now);
    const Go1Command c = run.go1.go1Command(run.machine.update(run.now));
    EXPECT_EQ(run.machine.stateName(), "standing") << distance << " " << bearing;
    EXPECT_EQ(c.vx, 0.0);
    EXPECT_EQ(c.yaw_speed, 0.0);
    // And it stays so when the position comes back: a new beckoning is needed.
    run.hold(seen(Gesture::None, 9.0, 0.1), 0.5);
    EXPECT_EQ(run.max_speed, 0.0);
  }
}

TEST(BehaviorInput, AFrameWithoutAUserKeepsTheApproachWaitingNotWalkingBlindly) {
  Session run;
  run.hold(seen(Gesture::Beckoning, 10.0, 0.1), 0.5);
  ASSERT_EQ(run.machine.stateName(), "approach");
  GestureObservation nobody;  // user_found false: no identity, NaN position
  run.hold(nobody, 1.0);
  EXPECT_EQ(run.last.vx, 0.0) << "the user is lost: walk in place";
  EXPECT_EQ(run.last.yaw_speed, 0.0);
}

TEST(BehaviorInput, RepeatedFaultsAreOneLogLine) {
  Session run;
  run.machine.takeTransitions();
  for (int i = 0; i < 100; ++i) {
    run.machine.setFault("bad GestureStamped: 'distance' = " + std::to_string(1e9 + i) + " m", i * kFrame);
  }
  int logged = 0;
  for (const auto& t : run.machine.takeTransitions()) logged += t.quiet ? 0 : 1;
  EXPECT_EQ(logged, 1);
  EXPECT_EQ(run.machine.stateName(), "fault");
  run.machine.setFault("bad GestureStamped: 'bearing' = inf", 20.0);
  int later = 0;
  for (const auto& t : run.machine.takeTransitions()) later += t.quiet ? 0 : 1;
  EXPECT_EQ(later, 1) << "after the throttle interval the next fault is logged, with the count";
  EXPECT_NE(run.machine.lastCause().find("99 more faults"), std::string::npos) << run.machine.lastCause();
}

TEST(BehaviorInput, UserLimitsAreReadFromYamlAndChecked) {
  const BehaviorConfig c = parseBehaviorConfig("user:\n  max_range_m: 25\n  max_bearing_rad: 0.8\n", "test");
  EXPECT_DOUBLE_EQ(c.user.max_range_m, 25.0);
  EXPECT_DOUBLE_EQ(c.user.max_bearing_rad, 0.8);
  EXPECT_THROW(parseBehaviorConfig("user:\n  max_range_m: 0.5\n", "test"), Error);
  EXPECT_THROW(parseBehaviorConfig("user:\n  max_bearing_rad: 4\n", "test"), Error);
  EXPECT_THROW(parseBehaviorConfig("user:\n  max_rang_m: 25\n", "test"), Error);
  EXPECT_THROW(parseBehaviorConfig("user:\n  max_range_m: 1.5\n", "test"), Error) << "below the standoff";
}

}  // namespace
}  // namespace urgr
