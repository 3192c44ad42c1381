// The robot-neutral intent of each gesture, the robot adapters that turn it into a robot's command
// (Go1, cmd_vel), their registry (with a test double registered like the real ones), and the renamed
// behaviour keys.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <fstream>
#include <sstream>
#include <string>
#include <variant>
#include <vector>

#include "urgr/behavior/behavior.hpp"
#include "urgr/behavior/behavior_config.hpp"
#include "urgr/behavior/cmd_vel_adapter.hpp"
#include "urgr/common/error.hpp"
#include "urgr/behavior/go1_adapter.hpp"
#include "urgr/behavior/robot_adapter.hpp"

#ifndef URGR_SOURCE_DIR
#error "URGR_SOURCE_DIR must point at the package root"
#endif

namespace urgr {
namespace {

constexpr double kFrame = 1.0 / 30.0;
const double kNaN = std::nan("");

GestureObservation seen(Gesture gesture, std::string arm = "", double distance = kNaN, double bearing = kNaN) {
  GestureObservation o;
  o.gesture = gesture;
  o.confidence = 0.95;
  o.arm = std::move(arm);
  o.distance_m = distance;
  o.bearing_rad = bearing;
  o.user_id = 1;
  return o;
}

BehaviorConfig enabledConfig() {
  BehaviorConfig c = defaultBehaviorConfig();
  c.start_enabled = true;
  return c;
}

// Holds `o` for `seconds` at the recognizer's frame rate; returns the last intent.
MotionIntent hold(BehaviorStateMachine& machine, double& now, const GestureObservation& o, double seconds) {
  MotionIntent last;
  for (const double end = now + seconds; now < end; now += kFrame) {
    machine.observe(o, now);
    last = machine.update(now);
  }
  return last;
}

std::string errorOf(const std::string& yaml) {
  try {
    parseBehaviorConfig(yaml, "test.yaml");
  } catch (const Error& e) {
    return e.what();
  }
  return "";
}

// ------------------------------------------------------------------------- the intent of each gesture

TEST(MotionIntentOfGestures, PointingStepsSidewaysToThePointedSide) {
  for (const auto& [arm, vy] : {std::pair{"left", -0.3}, std::pair{"right", 0.3}, std::pair{"", 0.3}}) {
    BehaviorStateMachine machine(enabledConfig(), 0.0);
    double now = 0.0;
    const MotionIntent intent = hold(machine, now, seen(Gesture::Pointing, arm), 0.5);
    EXPECT_EQ(intent.posture, PostureIntent::Stand) << arm;
    EXPECT_TRUE(intent.walk) << arm;
    EXPECT_DOUBLE_EQ(intent.velocity.vy, vy) << "arm '" << arm << "' (the user's left is the robot's right)";
    EXPECT_EQ(intent.velocity.vx, 0.0);
    EXPECT_EQ(intent.velocity.yaw_rate, 0.0);
  }
}

TEST(MotionIntentOfGestures, ThumbsUpTiltsWithoutMoving) {
  BehaviorStateMachine machine(enabledConfig(), 0.0);
  double now = 0.0;
  const MotionIntent intent = hold(machine, now, seen(Gesture::ThumbsUp), 0.5);
  EXPECT_EQ(intent.posture, PostureIntent::Tilt);
  EXPECT_DOUBLE_EQ(intent.pitch_rad, 0.3);
  EXPECT_FALSE(intent.moves());
  EXPECT_TRUE(hold(machine, now, seen(Gesture::None), 2.0).isStop()) << "the tilt ends after hold_s";
}

TEST(MotionIntentOfGestures, ThumbsDownLiesDownAndTheNextMotionStandsUpFirst) {
  BehaviorStateMachine machine(enabledConfig(), 0.0);
  double now = 0.0;
  EXPECT_EQ(hold(machine, now, seen(Gesture::ThumbsDown), 3.0).posture, PostureIntent::LieDown);
  const MotionIntent getting_up = hold(machine, now, seen(Gesture::Pointing, "right"), 0.5);
  EXPECT_EQ(getting_up.posture, PostureIntent::StandUp);
  EXPECT_FALSE(getting_up.moves());
  const MotionIntent stepping = hold(machine, now, seen(Gesture::Pointing, "right"), 2.0);
  EXPECT_EQ(stepping.posture, PostureIntent::Stand);
  EXPECT_GT(stepping.velocity.vy, 0.0) << "the side step starts once stood up";
}

TEST(MotionIntentOfGestures, BeckoningWalksTowardTheUserAndStopHalts) {
  BehaviorStateMachine machine(enabledConfig(), 0.0);
  double now = 0.0;
  const MotionIntent approach = hold(machine, now, seen(Gesture::Beckoning, "", 10.0, 0.3), 0.5);
  EXPECT_TRUE(approach.walk);
  EXPECT_NEAR(approach.velocity.vx, 0.5 * std::cos(0.3), 1e-12);
  EXPECT_NEAR(approach.velocity.yaw_rate, 0.3, 1e-12) << "yaw_gain 1 x bearing: toward the user";
  const MotionIntent halted = hold(machine, now, seen(Gesture::Stop, "", 10.0, 0.3), 0.5);
  EXPECT_TRUE(halted.isStop());
}

TEST(MotionIntentOfGestures, NoneKeepsStandingAndSilenceStops) {
  BehaviorStateMachine machine(enabledConfig(), 0.0);
  double now = 0.0;
  EXPECT_TRUE(hold(machine, now, seen(Gesture::None), 1.0).isStop());
  EXPECT_TRUE(hold(machine, now, seen(Gesture::Pointing, "left"), 0.5).moves());
  now += 0.6;  // past gesture_timeout_s
  EXPECT_TRUE(machine.update(now).isStop());
}

// ------------------------------------------------------------------------------------ Go1 adapter

MotionIntent walking(double vx, double vy, double yaw_rate) {
  MotionIntent intent;
  intent.walk = true;
  intent.velocity = {vx, vy, yaw_rate};
  return intent;
}

TEST(Go1Adapter, EachPostureHasItsMode) {
  const Go1Adapter go1;
  MotionIntent intent;
  EXPECT_EQ(go1.go1Command(intent).mode, Go1Mode::Idle);
  intent.posture = PostureIntent::LieDown;
  EXPECT_EQ(go1.go1Command(intent).mode, Go1Mode::StandDown);
  intent.posture = PostureIntent::StandUp;
  EXPECT_EQ(go1.go1Command(intent).mode, Go1Mode::StandUp);
  intent.posture = PostureIntent::Tilt;
  intent.pitch_rad = -0.2;
  const Go1Command tilt = go1.go1Command(intent);
  EXPECT_EQ(tilt.mode, Go1Mode::ForceStand);
  EXPECT_DOUBLE_EQ(tilt.euler[1], -0.2);
  EXPECT_FALSE(tilt.hasVelocity());
  const Go1Command walk = go1.go1Command(walking(0.0, 0.0, 0.0));
  EXPECT_EQ(walk.mode, Go1Mode::Walk) << "zero velocity walks on the spot";
  EXPECT_EQ(walk.gait, Go1Gait::Trot);
}

TEST(Go1Adapter, ClampsToTheGo1RangesAndDropsNaN) {
  const Go1Adapter go1;
  const Go1Command c = go1.go1Command(walking(3.0, -2.0, kNaN));
  EXPECT_DOUBLE_EQ(c.vx, 1.5);
  EXPECT_DOUBLE_EQ(c.vy, -1.0);
  EXPECT_DOUBLE_EQ(c.yaw_speed, 0.0);
  EXPECT_DOUBLE_EQ(go1.go1Command(walking(-5.0, 0.0, -9.0)).vx, -1.1);
  EXPECT_DOUBLE_EQ(go1.go1Command(walking(0.0, 0.0, -9.0)).yaw_speed, -4.0);
  MotionIntent tilt;
  tilt.posture = PostureIntent::Tilt;
  tilt.pitch_rad = 1.2;
  EXPECT_DOUBLE_EQ(go1.go1Command(tilt).euler[1], 0.75);
}

TEST(Go1Adapter, ParametersSetTheGaitAndBody) {
  BehaviorConfig config = parseBehaviorConfig(
      "robot: {go1: {gait_type: 3, body_height: -0.05, foot_raise_height: 0.02}}\n"
      "gestures: {beckoning: {max_yaw_speed: 0.5}}",
      "test.yaml");
  const auto adapter = makeRobotAdapter(config, "test.yaml");
  const auto* go1 = dynamic_cast<const Go1Adapter*>(adapter.get());
  ASSERT_NE(go1, nullptr);
  const Go1Command c = go1->go1Command(walking(0.0, 0.0, 2.0));
  EXPECT_EQ(c.gait, Go1Gait::ClimbStair);
  EXPECT_DOUBLE_EQ(c.yaw_speed, 0.7) << "the stair gait's yawSpeed limit";
  EXPECT_DOUBLE_EQ(c.body_height, -0.05);
  EXPECT_DOUBLE_EQ(c.foot_raise_height, 0.02);
  EXPECT_EQ(std::get<Go1Command>(adapter->stopCommand()).mode, Go1Mode::Idle);
  EXPECT_FALSE(std::get<Go1Command>(adapter->stopCommand()).hasVelocity());
}

TEST(Go1Adapter, RefusesParametersAndBehavioursBeyondTheGo1) {
  EXPECT_NE(errorOf("robot: {go1: {gait_type: 0}}").find("robot.go1.gait_type"), std::string::npos);
  EXPECT_NE(errorOf("robot: {go1: {gait_type: 1.5}}").find("integer"), std::string::npos);
  EXPECT_NE(errorOf("robot: {go1: {speed: 1}}").find("robot.go1.speed"), std::string::npos);
  const std::string side = errorOf("gestures: {pointing: {speed_mps: 1.2}}");
  EXPECT_NE(side.find("gestures.pointing.speed_mps"), std::string::npos) << side;
  EXPECT_NE(side.find("Go1"), std::string::npos) << side;
}

// -------------------------------------------------------------------------------- cmd_vel adapter

BehaviorConfig cmdVelConfig(const std::string& extra = "") {
  return parseBehaviorConfig("start_enabled: true\nrobot: {adapter: cmd_vel" + extra + "}\n", "test.yaml");
}

TEST(CmdVelAdapter, WalkingIsAClampedTwist) {
  CmdVelAdapter base(CmdVelAdapterParams{0.8, 0.4, 1.0});
  const BodyVelocity v = base.velocity(walking(0.5, -0.2, 0.3));
  EXPECT_DOUBLE_EQ(v.vx, 0.5);
  EXPECT_DOUBLE_EQ(v.vy, -0.2);
  EXPECT_DOUBLE_EQ(v.yaw_rate, 0.3);
  const BodyVelocity clamped = base.velocity(walking(-3.0, 1.0, kNaN));
  EXPECT_DOUBLE_EQ(clamped.vx, -0.8);
  EXPECT_DOUBLE_EQ(clamped.vy, 0.4);
  EXPECT_DOUBLE_EQ(clamped.yaw_rate, 0.0);
  EXPECT_TRUE(base.velocity(MotionIntent::stop()).isZero());
  EXPECT_TRUE(base.takeNotes().empty());
}

TEST(CmdVelAdapter, PosturesAreIgnoredWithOneNoteEach) {
  CmdVelAdapter base;
  MotionIntent lie;
  lie.posture = PostureIntent::LieDown;
  lie.walk = true;
  lie.velocity = {1.0, 0.0, 0.0};
  EXPECT_TRUE(base.velocity(lie).isZero()) << "a posture holds the base still";
  EXPECT_TRUE(base.velocity(lie).isZero());
  MotionIntent tilt;
  tilt.posture = PostureIntent::Tilt;
  tilt.pitch_rad = 0.3;
  EXPECT_TRUE(base.velocity(tilt).isZero());
  const std::vector<std::string> notes = base.takeNotes();
  ASSERT_EQ(notes.size(), 2u) << "one note per posture, not one per tick";
  EXPECT_NE(notes[0].find("lie_down"), std::string::npos) << notes[0];
  EXPECT_NE(notes[1].find("tilt"), std::string::npos) << notes[1];
  base.velocity(lie);
  EXPECT_TRUE(base.takeNotes().empty());
}

TEST(CmdVelAdapter, ChosenByTheConfigItDrivesEveryGesture) {
  const BehaviorConfig config = cmdVelConfig();
  const auto adapter = makeRobotAdapter(config, "test.yaml");
  ASSERT_EQ(adapter->name(), "cmd_vel");
  EXPECT_TRUE(std::get<BodyVelocity>(adapter->stopCommand()).isZero());
  BehaviorStateMachine machine(config, 0.0);
  double now = 0.0;
  const auto command = adapter->command(hold(machine, now, seen(Gesture::Beckoning, "", 10.0, -0.2), 0.5));
  const BodyVelocity& v = std::get<BodyVelocity>(command);
  EXPECT_NEAR(v.vx, 0.5 * std::cos(0.2), 1e-12);
  EXPECT_NEAR(v.yaw_rate, -0.2, 1e-12);
  hold(machine, now, seen(Gesture::Stop), 0.5);
  EXPECT_TRUE(std::get<BodyVelocity>(adapter->command(hold(machine, now, seen(Gesture::ThumbsDown), 0.5))).isZero());
  EXPECT_EQ(adapter->takeNotes().size(), 1u) << "lying down is said once";
}

TEST(CmdVelAdapter, RefusesABehaviourBeyondTheBase) {
  const std::string fast = errorOf("robot: {adapter: cmd_vel, cmd_vel: {max_vx_mps: 0.4}}");
  EXPECT_NE(fast.find("gestures.beckoning.speed_mps"), std::string::npos) << fast;
  EXPECT_NE(fast.find("max_vx_mps"), std::string::npos) << fast;
  const std::string sideways = errorOf("robot: {adapter: cmd_vel, cmd_vel: {max_vy_mps: 0}}");
  EXPECT_NE(sideways.find("side_step"), std::string::npos) << sideways;
  EXPECT_TRUE(errorOf("robot: {adapter: cmd_vel, cmd_vel: {max_vy_mps: 0}}\n"
                      "gestures: {pointing: {behavior: keep}}")
                  .empty())
      << "a differential drive without the side step";
  // The Go1's floor of 0.2 m/s is the Go1's: a slow base may approach at 0.1 m/s.
  EXPECT_TRUE(errorOf("robot: {adapter: cmd_vel}\ngestures: {beckoning: {speed_mps: 0.1}}").empty());
  EXPECT_FALSE(errorOf("gestures: {beckoning: {speed_mps: 0.1}}").empty());
}

// ------------------------------------------------------------------------------------ registry

// A robot that records what it is asked: registered exactly like go1 and cmd_vel.
struct Recorded {
  std::vector<MotionIntent> intents;
  double gain = 0.0;
};
Recorded g_recorded;

class TestDoubleAdapter : public RobotAdapter {
 public:
  explicit TestDoubleAdapter(double gain) : gain_(gain) { g_recorded.gain = gain; }
  static std::unique_ptr<RobotAdapter> create(const AdapterParamReader& params) {
    params.rejectUnknown({"gain"});
    return std::make_unique<TestDoubleAdapter>(params.number("gain", 1.0, 0.0, 10.0, ""));
  }
  std::string name() const override { return "test_double"; }
  void checkBehavior(const BehaviorConfig& config, const std::string& source) const override {
    if (config.response(Gesture::Beckoning).approach.speed_mps > 0.6) {
      throw Error(source + ": 'gestures.beckoning.speed_mps' is too fast for the test double");
    }
  }
  RobotCommand command(const MotionIntent& intent) override {
    g_recorded.intents.push_back(intent);
    return BodyVelocity{gain_ * intent.velocity.vx, gain_ * intent.velocity.vy, gain_ * intent.velocity.yaw_rate};
  }
  RobotCommand stopCommand() const override { return BodyVelocity{}; }

 private:
  double gain_;
};

// Registered as go1 and cmd_vel register themselves, at static initialisation from its own file.
URGR_REGISTER_ROBOT_ADAPTER("test_double", &TestDoubleAdapter::create)

TEST(RobotAdapterRegistry, HoldsTheBuiltInAdapters) {
  const std::vector<std::string> names = robotAdapters().names();
  EXPECT_NE(std::find(names.begin(), names.end(), "go1"), names.end());
  EXPECT_NE(std::find(names.begin(), names.end(), "cmd_vel"), names.end());
  EXPECT_EQ(makeRobotAdapter(defaultBehaviorConfig(), "defaults")->name(), "go1") << "go1 is the default";
}

TEST(RobotAdapterRegistry, ATestDoubleRegisteredLikeTheRealOnesDrivesTheBehaviour) {
  const BehaviorConfig config = parseBehaviorConfig(
      "start_enabled: true\nrobot: {adapter: test_double, test_double: {gain: 2.0}}\n", "test.yaml");
  const auto adapter = makeRobotAdapter(config, "test.yaml");
  ASSERT_EQ(adapter->name(), "test_double");
  EXPECT_DOUBLE_EQ(g_recorded.gain, 2.0) << "its parameters come from robot.test_double";
  g_recorded.intents.clear();
  BehaviorStateMachine machine(config, 0.0);
  double now = 0.0;
  const auto command = adapter->command(hold(machine, now, seen(Gesture::Pointing, "left"), 0.5));
  EXPECT_DOUBLE_EQ(std::get<BodyVelocity>(command).vy, -0.6);
  ASSERT_EQ(g_recorded.intents.size(), 1u);
  EXPECT_DOUBLE_EQ(g_recorded.intents[0].velocity.vy, -0.3);

  const std::string refused = errorOf("robot: {adapter: test_double}\ngestures: {beckoning: {speed_mps: 0.7}}");
  EXPECT_NE(refused.find("too fast for the test double"), std::string::npos) << "its checks run at parse time";
  EXPECT_NE(errorOf("robot: {test_double: {gian: 1}}").find("robot.test_double.gian"), std::string::npos)
      << "the block of an adapter not chosen is checked too";
}

TEST(RobotAdapterRegistry, UnknownAndDuplicateNamesAreErrors) {
  const std::string unknown = errorOf("robot: {adapter: spot}");
  EXPECT_NE(unknown.find("'robot.adapter' = 'spot'"), std::string::npos) << unknown;
  EXPECT_NE(unknown.find("cmd_vel, go1"), std::string::npos) << "the error lists the registered ones: " << unknown;
  EXPECT_NE(errorOf("robot: {spot: {speed: 1}}").find("robot.spot"), std::string::npos);
  EXPECT_THROW(robotAdapters().add("go1", &Go1Adapter::create), Error) << "go1 registers itself once";
  RobotAdapterRegistry registry;
  registry.add("go1", &Go1Adapter::create);
  EXPECT_THROW(registry.add("go1", &Go1Adapter::create), Error);
  EXPECT_THROW(registry.add("adapter", &Go1Adapter::create), Error);
  EXPECT_THROW(registry.create("spot", {}, "test"), Error);
}

// ------------------------------------------------------------------------------- renamed keys

TEST(RenamedBehaviorKeys, OldNamesAreReadWithADeprecationNote) {
  std::vector<std::string> notes;
  const BehaviorConfig c = parseBehaviorConfig(
      "rate: 20\nenable_on_start: true\nrobot: {gait_type: 2, body_height: -0.1}\n", "test.yaml", &notes);
  EXPECT_EQ(c.rate_hz, 20.0);
  EXPECT_TRUE(c.start_enabled);
  EXPECT_EQ(c.robot.params.at("go1").at("gait_type"), 2.0);
  EXPECT_EQ(c.robot.params.at("go1").at("body_height"), -0.1);
  ASSERT_EQ(notes.size(), 4u);
  EXPECT_NE(notes[0].find("'rate' is deprecated: use 'rate_hz'"), std::string::npos) << notes[0];
}

TEST(RenamedBehaviorKeys, AnOldNameOverridesTheNewOneBesideIt) {
  // The shipped YAML sets rate_hz; an old override (~rate, behavior_rate) must still win, as it did.
  std::vector<std::string> notes;
  const BehaviorConfig c = parseBehaviorConfig("rate_hz: 50\nbehavior_rate: 25\n", "test.yaml", &notes);
  EXPECT_EQ(c.rate_hz, 25.0);
  ASSERT_EQ(notes.size(), 1u);
  EXPECT_NE(notes[0].find("replaces 'rate_hz' = 50"), std::string::npos) << notes[0];
  EXPECT_TRUE(errorOf("rate_hz: 50").empty());
  EXPECT_NE(errorOf("rate: 5000").find("(set as 'rate', its deprecated name)"), std::string::npos)
      << errorOf("rate: 5000");
}

TEST(RenamedBehaviorKeys, DocsListEveryRename) {
  std::ifstream in(std::string(URGR_SOURCE_DIR) + "/docs/PARAMETERS.md");
  ASSERT_TRUE(in);
  std::stringstream text;
  text << in.rdbuf();
  for (const RenamedKey& rename : renamedBehaviorKeys()) {
    const std::string row = "| `" + std::string(rename.old_key) + "` | `" + std::string(rename.new_key) + "` |";
    EXPECT_NE(text.str().find(row), std::string::npos) << "docs/PARAMETERS.md lacks the row " << row;
  }
}

}  // namespace
}  // namespace urgr
