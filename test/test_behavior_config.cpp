// The behaviour YAML parser and validator: defaults, overrides, and an error naming the key and value
// for every kind of bad input.
#include <gtest/gtest.h>

#include <string>

#include "urgr/behavior/behavior_config.hpp"
#include "urgr/common/error.hpp"

#ifndef URGR_SOURCE_DIR
#error "URGR_SOURCE_DIR must point at the package root"
#endif

namespace urgr {
namespace {

std::string errorOf(const std::string& yaml) {
  try {
    parseBehaviorConfig(yaml, "test.yaml");
  } catch (const Error& e) {
    return e.what();
  }
  return "";
}

// Expects the error message to name the source and every fragment.
void expectError(const std::string& yaml, std::initializer_list<const char*> fragments) {
  const std::string message = errorOf(yaml);
  ASSERT_FALSE(message.empty()) << "accepted:\n" << yaml;
  EXPECT_NE(message.find("test.yaml"), std::string::npos) << message;
  for (const char* fragment : fragments) {
    EXPECT_NE(message.find(fragment), std::string::npos) << "'" << fragment << "' not in: " << message;
  }
}

TEST(BehaviorConfig, ShippedFileIsTheDefaults) {
  const BehaviorConfig shipped = loadBehaviorConfig(std::string(URGR_SOURCE_DIR) + "/config/behavior.yaml");
  const BehaviorConfig defaults = defaultBehaviorConfig();
  EXPECT_EQ(shipped.rate_hz, defaults.rate_hz);
  EXPECT_EQ(shipped.start_enabled, defaults.start_enabled);
  EXPECT_EQ(shipped.gesture_timeout_s, defaults.gesture_timeout_s);
  EXPECT_EQ(shipped.recognition.agreement_k, defaults.recognition.agreement_k);
  EXPECT_EQ(shipped.recognition.agreement_n, defaults.recognition.agreement_n);
  EXPECT_EQ(shipped.recognition.confidence_threshold, defaults.recognition.confidence_threshold);
  EXPECT_EQ(shipped.recognition.require_onset, defaults.recognition.require_onset);
  for (Gesture g : kAllGestures) {
    EXPECT_EQ(shipped.response(g).kind, defaults.response(g).kind) << gestureName(g);
  }
  EXPECT_EQ(shipped.response(Gesture::Beckoning).approach.standoff_m,
            defaults.response(Gesture::Beckoning).approach.standoff_m);
}

TEST(BehaviorConfig, PaperMappingByDefault) {
  const BehaviorConfig c = parseBehaviorConfig("", "empty.yaml");
  EXPECT_EQ(c.response(Gesture::None).kind, BehaviorKind::Keep);
  EXPECT_EQ(c.response(Gesture::Pointing).kind, BehaviorKind::SideStep);
  EXPECT_EQ(c.response(Gesture::ThumbsUp).kind, BehaviorKind::Tilt);
  EXPECT_EQ(c.response(Gesture::ThumbsDown).kind, BehaviorKind::LieDown);
  EXPECT_EQ(c.response(Gesture::Beckoning).kind, BehaviorKind::Approach);
  EXPECT_EQ(c.response(Gesture::Stop).kind, BehaviorKind::Halt);
  EXPECT_FALSE(c.start_enabled);
  EXPECT_DOUBLE_EQ(c.gesture_timeout_s, 0.5);
  EXPECT_DOUBLE_EQ(c.rate_hz, 50.0);
}

TEST(BehaviorConfig, OverridesAndRemapping) {
  const BehaviorConfig c = parseBehaviorConfig(R"(
rate_hz: 100
start_enabled: true
recognition: {agreement_k: 6, agreement_n: 8, require_onset: true}
gestures:
  pointing: {speed_mps: 0.5, unknown_arm: ignore}
  thumbs_up: {behavior: approach, standoff_m: 4}
)", "test.yaml");
  EXPECT_DOUBLE_EQ(c.rate_hz, 100.0);
  EXPECT_TRUE(c.start_enabled);
  EXPECT_EQ(c.recognition.agreement_k, 6);
  EXPECT_TRUE(c.recognition.require_onset);
  EXPECT_FALSE(parseBehaviorConfig("", "empty.yaml").recognition.require_onset) << "off unless asked";
  EXPECT_DOUBLE_EQ(c.response(Gesture::Pointing).side_step.speed_mps, 0.5);
  EXPECT_DOUBLE_EQ(c.response(Gesture::Pointing).side_step.duration_s, 2.0);
  EXPECT_EQ(c.response(Gesture::Pointing).side_step.unknown_arm, UnknownArmSide::Ignore);
  EXPECT_EQ(c.response(Gesture::ThumbsUp).kind, BehaviorKind::Approach);
  EXPECT_DOUBLE_EQ(c.response(Gesture::ThumbsUp).approach.standoff_m, 4.0);
}

TEST(BehaviorConfig, NegativeSpeed) {
  expectError("gestures: {pointing: {speed_mps: -0.3}}", {"gestures.pointing.speed_mps", "-0.3"});
}

TEST(BehaviorConfig, SpeedTooSlowForTheGo1) {
  expectError("gestures: {beckoning: {speed_mps: 0.1}}", {"gestures.beckoning.speed_mps", "0.1", "0.2"});
}

TEST(BehaviorConfig, SpeedAboveTheGo1Range) {
  expectError("gestures: {beckoning: {speed_mps: 2.0}}", {"gestures.beckoning.speed_mps", "2", "1.5"});
}

TEST(BehaviorConfig, PitchOutOfRange) {
  expectError("gestures: {thumbs_up: {pitch_rad: 0.9}}", {"gestures.thumbs_up.pitch_rad", "0.9", "0.75"});
}

TEST(BehaviorConfig, YawSpeedAboveTheStairGaitLimit) {
  expectError("robot: {gait_type: 3}\ngestures: {beckoning: {max_yaw_speed: 1.0}}",
              {"gestures.beckoning.max_yaw_speed", "0.7"});
}

TEST(BehaviorConfig, UnknownGestureName) {
  expectError("gestures: {wave: {behavior: halt}}", {"gestures.wave", "not a gesture"});
}

TEST(BehaviorConfig, UnknownBehaviour) {
  expectError("gestures: {pointing: {behavior: dance}}", {"gestures.pointing.behavior", "dance"});
}

TEST(BehaviorConfig, MisspelledKey) {
  expectError("gestures: {pointing: {sped_mps: 0.3}}", {"gestures.pointing.sped_mps", "not a known key"});
  expectError("recognitoin: {agreement_k: 3}", {"recognitoin"});
}

TEST(BehaviorConfig, ParameterOfAnotherBehaviour) {
  expectError("gestures: {stop: {speed_mps: 0.3}}", {"gestures.stop.speed_mps"});
}

TEST(BehaviorConfig, NotANumber) {
  expectError("gestures: {pointing: {speed_mps: fast}}", {"gestures.pointing.speed_mps", "fast"});
  expectError("gesture_timeout_s: .nan", {"gesture_timeout_s"});
  expectError("recognition: {agreement_k: 2.5}", {"recognition.agreement_k", "2.5"});
  expectError("start_enabled: maybe", {"start_enabled", "maybe"});
  expectError("recognition: {require_onset: 2}", {"recognition.require_onset", "2"});
}

TEST(BehaviorConfig, AgreementMustBeAStrictMajority) {
  expectError("recognition: {agreement_k: 6, agreement_n: 5}", {"recognition.agreement_k", "6"});
  expectError("recognition: {agreement_k: 2, agreement_n: 4}", {"recognition.agreement_k", "majority"});
}

TEST(BehaviorConfig, TimingsAndRates) {
  expectError("rate_hz: 0", {"rate_hz", "0"});
  expectError("rate_hz: 1000", {"rate_hz", "1000"});
  expectError("gesture_timeout_s: -1", {"gesture_timeout_s", "-1"});
  expectError("rate_hz: 5\ngesture_timeout_s: 0.3", {"gesture_timeout_s", "two command periods"});
  expectError("recognition: {confidence_threshold: 1.5}", {"recognition.confidence_threshold", "1.5"});
  expectError("posture: {stand_up_time_s: 0}", {"posture.stand_up_time_s"});
  expectError("robot: {gait_type: 7}", {"robot.gait_type", "7"});
  expectError("robot: {body_height: 0.2}", {"robot.body_height", "0.2"});
}

TEST(BehaviorConfig, StopMustHalt) {
  expectError("gestures: {stop: {behavior: approach}}", {"gestures.stop.behavior", "halt"});
}

TEST(BehaviorConfig, MalformedYaml) {
  expectError("gestures: {pointing: [", {"not valid YAML"});
  expectError("- 1\n- 2\n", {"mapping"});
  expectError("gestures: [pointing]", {"gestures", "mapping"});
  expectError("gestures: {pointing: 3}", {"gestures.pointing", "mapping"});
}

TEST(BehaviorConfig, UnreadableFileNamesIt) {
  try {
    loadBehaviorConfig("/nonexistent/behavior.yaml");
    FAIL() << "no error";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("/nonexistent/behavior.yaml"), std::string::npos);
  }
}

// Every prefix of the shipped file either parses or is an urgr::Error: never a crash or another
// exception type (a cheap stand-in until the fuzzing issue fuzzes the parser properly).
TEST(BehaviorConfig, TruncatedFilesNeverCrash) {
  std::string text;
  {
    FILE* f = std::fopen((std::string(URGR_SOURCE_DIR) + "/config/behavior.yaml").c_str(), "rb");
    ASSERT_NE(f, nullptr);
    char buffer[4096];
    std::size_t n = 0;
    while ((n = std::fread(buffer, 1, sizeof(buffer), f)) > 0) text.append(buffer, n);
    std::fclose(f);
  }
  for (std::size_t length = 0; length <= text.size(); length += 7) {
    try {
      parseBehaviorConfig(text.substr(0, length), "prefix");
    } catch (const Error&) {
    }
  }
}

}  // namespace
}  // namespace urgr
