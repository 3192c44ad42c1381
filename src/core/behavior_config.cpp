#include "urgr/behavior_config.hpp"

#include <yaml-cpp/yaml.h>

#include <cmath>
#include <fstream>
#include <set>
#include <sstream>

#include "urgr/error.hpp"

namespace urgr {
namespace {

constexpr std::array<std::string_view, 6> kKindNames = {"keep",     "halt",     "side_step",
                                                        "tilt",     "lie_down", "approach"};

std::string formatNumber(double value) {
  std::ostringstream out;
  out << value;
  return out.str();
}

// Every read goes through this class so that each error message carries the source and the full key
// path, and so that no yaml-cpp exception (or a crash on an odd document) escapes the parser.
class YamlReader {
 public:
  explicit YamlReader(std::string source) : source_(std::move(source)) {}

  [[noreturn]] void fail(const std::string& key, const std::string& what) const {
    throw Error(source_ + ": '" + key + "' " + what);
  }

  void requireMap(const YAML::Node& node, const std::string& key) const {
    if (!node.IsMap()) fail(key.empty() ? "<document>" : key, "must be a mapping of key: value");
  }

  // Unknown keys are errors: a typo such as "sped_mps" must not silently fall back to a default.
  void rejectUnknownKeys(const YAML::Node& map, const std::string& prefix,
                         const std::set<std::string>& allowed) const {
    for (const auto& item : map) {
      if (!item.first.IsScalar()) fail(prefix + "<key>", "keys must be plain names");
      const std::string name = item.first.Scalar();
      if (allowed.count(name) == 0) {
        std::string list;
        for (const auto& a : allowed) list += (list.empty() ? "" : ", ") + a;
        fail(join(prefix, name), "is not a known key (expected one of: " + list + ")");
      }
    }
  }

  void readDouble(const YAML::Node& map, const std::string& prefix, const char* name,
                  double& value) const {
    const YAML::Node node = map[name];
    if (!node) return;
    const std::string key = join(prefix, name);
    if (!node.IsScalar()) fail(key, "must be a number");
    double parsed = 0.0;
    if (!YAML::convert<double>::decode(node, parsed) || !std::isfinite(parsed)) {
      fail(key, "must be a finite number, got '" + node.Scalar() + "'");
    }
    value = parsed;
  }

  void readInt(const YAML::Node& map, const std::string& prefix, const char* name, int& value) const {
    const YAML::Node node = map[name];
    if (!node) return;
    const std::string key = join(prefix, name);
    long long parsed = 0;
    if (!node.IsScalar() || !YAML::convert<long long>::decode(node, parsed) || parsed < -1000000 ||
        parsed > 1000000) {
      fail(key, "must be an integer, got '" + (node.IsScalar() ? node.Scalar() : "<non-scalar>") + "'");
    }
    value = static_cast<int>(parsed);
  }

  void readBool(const YAML::Node& map, const std::string& prefix, const char* name, bool& value) const {
    const YAML::Node node = map[name];
    if (!node) return;
    bool parsed = false;
    if (!node.IsScalar() || !YAML::convert<bool>::decode(node, parsed)) {
      fail(join(prefix, name), "must be true or false, got '" +
                                   (node.IsScalar() ? node.Scalar() : "<non-scalar>") + "'");
    }
    value = parsed;
  }

  std::string readString(const YAML::Node& node, const std::string& key) const {
    if (!node.IsScalar()) fail(key, "must be a name");
    return node.Scalar();
  }

  static std::string join(const std::string& prefix, const std::string& name) {
    return prefix.empty() ? name : prefix + "." + name;
  }

 private:
  std::string source_;
};

BehaviorKind parseKind(const YamlReader& reader, const YAML::Node& node, const std::string& key) {
  const std::string name = reader.readString(node, key);
  for (std::size_t i = 0; i < kKindNames.size(); ++i) {
    if (kKindNames[i] == name) return static_cast<BehaviorKind>(i);
  }
  reader.fail(key, "= '" + name +
                       "' is not a behaviour (expected keep, halt, side_step, tilt, lie_down or approach)");
}

UnknownArmSide parseUnknownArm(const YamlReader& reader, const YAML::Node& node, const std::string& key) {
  const std::string name = reader.readString(node, key);
  if (name == "robot_left") return UnknownArmSide::RobotLeft;
  if (name == "robot_right") return UnknownArmSide::RobotRight;
  if (name == "ignore") return UnknownArmSide::Ignore;
  reader.fail(key, "= '" + name + "' is not one of robot_left, robot_right, ignore");
}

void parseGestureResponse(const YamlReader& reader, const YAML::Node& map, const std::string& prefix,
                          GestureResponse& response) {
  reader.requireMap(map, prefix);
  if (map["behavior"]) {
    const BehaviorKind kind = parseKind(reader, map["behavior"], prefix + ".behavior");
    if (kind != response.kind) response = GestureResponse{kind, {}, {}, {}};
  }
  std::set<std::string> allowed = {"behavior"};
  switch (response.kind) {
    case BehaviorKind::SideStep:
      allowed.insert({"speed_mps", "duration_s", "unknown_arm"});
      reader.rejectUnknownKeys(map, prefix, allowed);
      reader.readDouble(map, prefix, "speed_mps", response.side_step.speed_mps);
      reader.readDouble(map, prefix, "duration_s", response.side_step.duration_s);
      if (map["unknown_arm"]) {
        response.side_step.unknown_arm = parseUnknownArm(reader, map["unknown_arm"], prefix + ".unknown_arm");
      }
      break;
    case BehaviorKind::Tilt:
      allowed.insert({"pitch_rad", "hold_s"});
      reader.rejectUnknownKeys(map, prefix, allowed);
      reader.readDouble(map, prefix, "pitch_rad", response.tilt.pitch_rad);
      reader.readDouble(map, prefix, "hold_s", response.tilt.hold_s);
      break;
    case BehaviorKind::Approach:
      allowed.insert({"speed_mps", "standoff_m", "yaw_gain", "max_yaw_speed", "max_duration_s"});
      reader.rejectUnknownKeys(map, prefix, allowed);
      reader.readDouble(map, prefix, "speed_mps", response.approach.speed_mps);
      reader.readDouble(map, prefix, "standoff_m", response.approach.standoff_m);
      reader.readDouble(map, prefix, "yaw_gain", response.approach.yaw_gain);
      reader.readDouble(map, prefix, "max_yaw_speed", response.approach.max_yaw_speed);
      reader.readDouble(map, prefix, "max_duration_s", response.approach.max_duration_s);
      break;
    case BehaviorKind::Keep:
    case BehaviorKind::Halt:
    case BehaviorKind::LieDown:
      reader.rejectUnknownKeys(map, prefix, allowed);
      break;
  }
}

// Range checks. Each names the key as written in the YAML file.
class Validator {
 public:
  explicit Validator(const std::string& source) : source_(source) {}

  void range(const std::string& key, double value, double lo, double hi, const std::string& why) const {
    if (!(value >= lo && value <= hi)) {
      throw Error(source_ + ": '" + key + "' = " + formatNumber(value) + " is out of range [" +
                  formatNumber(lo) + ", " + formatNumber(hi) + "]" + (why.empty() ? "" : " (" + why + ")"));
    }
  }
  void positive(const std::string& key, double value, double hi, const std::string& why) const {
    if (!(value > 0.0 && value <= hi)) {
      throw Error(source_ + ": '" + key + "' = " + formatNumber(value) + " must be > 0 and <= " +
                  formatNumber(hi) + (why.empty() ? "" : " (" + why + ")"));
    }
  }
  [[noreturn]] void fail(const std::string& key, const std::string& what) const {
    throw Error(source_ + ": '" + key + "' " + what);
  }

 private:
  const std::string& source_;
};

}  // namespace

std::string_view behaviorKindName(BehaviorKind kind) {
  return kKindNames.at(static_cast<std::size_t>(kind));
}

BehaviorConfig defaultBehaviorConfig() {
  BehaviorConfig config;
  config.response(Gesture::None).kind = BehaviorKind::Keep;
  config.response(Gesture::Pointing).kind = BehaviorKind::SideStep;
  config.response(Gesture::ThumbsDown).kind = BehaviorKind::LieDown;
  config.response(Gesture::ThumbsUp).kind = BehaviorKind::Tilt;
  config.response(Gesture::Stop).kind = BehaviorKind::Halt;
  config.response(Gesture::Beckoning).kind = BehaviorKind::Approach;
  return config;
}

void validateBehaviorConfig(const BehaviorConfig& config, const std::string& source) {
  const Validator v(source);
  v.range("rate_hz", config.rate_hz, 1.0, 500.0, "the Go1 bridge runs at 500 Hz");
  v.positive("gesture_timeout_s", config.gesture_timeout_s, 10.0, "");
  if (config.gesture_timeout_s < 2.0 / config.rate_hz) {
    v.fail("gesture_timeout_s", "= " + formatNumber(config.gesture_timeout_s) +
                                    " must be at least two command periods (2 / rate_hz = " +
                                    formatNumber(2.0 / config.rate_hz) + " s)");
  }
  v.positive("max_gesture_age_s", config.max_gesture_age_s, 60.0, "s between a frame's stamp and its gesture's receipt");
  v.range("max_future_stamp_s", config.max_future_stamp_s, 0.0, 10.0, "s of clock skew tolerated");
  v.positive("posture.lie_down_time_s", config.lie_down_time_s, 10.0, "");
  v.positive("posture.stand_up_time_s", config.stand_up_time_s, 10.0, "");

  const RecognitionParams& r = config.recognition;
  v.range("recognition.confidence_threshold", r.confidence_threshold, 0.0, 1.0, "a probability");
  v.range("recognition.agreement_n", r.agreement_n, 1, 100, "frames");
  v.range("recognition.agreement_k", r.agreement_k, 1, r.agreement_n, "at most agreement_n");
  if (2 * r.agreement_k <= r.agreement_n) {
    v.fail("recognition.agreement_k", "= " + std::to_string(r.agreement_k) +
                                          " must be a strict majority of agreement_n = " +
                                          std::to_string(r.agreement_n) +
                                          ", or two gestures could be stable at once");
  }
  v.range("recognition.release_frames", r.release_frames, 1, 100, "frames");

  v.range("user.max_range_m", config.user.max_range_m, 1.0, 200.0, "m; the recognizer finds people to ~28 m");
  v.range("user.max_bearing_rad", config.user.max_bearing_rad, 0.05, 3.14159266, "rad from the optical axis");

  const int gait = static_cast<int>(config.robot.gait);
  if (gait < 1 || gait > 4) {
    v.fail("robot.gait_type", "= " + std::to_string(gait) +
                                  " must be 1 (trot), 2 (trot running), 3 (climb stair) or 4 (trot obstacle)");
  }
  v.range("robot.body_height", config.robot.body_height, Go1Ranges::kBodyHeightMin,
          Go1Ranges::kBodyHeightMax, "Go1 bodyHeight delta");
  v.range("robot.foot_raise_height", config.robot.foot_raise_height, -Go1Ranges::kFootRaiseMax,
          Go1Ranges::kFootRaiseMax, "Go1 footRaiseHeight delta");
  const double yaw_limit = maxYawSpeed(config.robot.gait);

  for (Gesture gesture : kAllGestures) {
    const GestureResponse& g = config.response(gesture);
    const std::string prefix = "gestures." + std::string(gestureName(gesture)) + ".";
    switch (g.kind) {
      case BehaviorKind::SideStep:
        v.range(prefix + "speed_mps", g.side_step.speed_mps, Go1Ranges::kMinEffectiveSpeed,
                Go1Ranges::kVyMax, "m/s; the Go1 does not move below 0.2 and walks sideways at most 1.0");
        v.positive(prefix + "duration_s", g.side_step.duration_s, 60.0, "s");
        break;
      case BehaviorKind::Tilt:
        v.range(prefix + "pitch_rad", g.tilt.pitch_rad, -Go1Ranges::kPitchMax, Go1Ranges::kPitchMax,
                "Go1 euler pitch");
        if (g.tilt.pitch_rad == 0.0) v.fail(prefix + "pitch_rad", "= 0 would not tilt at all");
        v.positive(prefix + "hold_s", g.tilt.hold_s, 60.0, "s");
        break;
      case BehaviorKind::Approach:
        v.range(prefix + "speed_mps", g.approach.speed_mps, Go1Ranges::kMinEffectiveSpeed,
                Go1Ranges::kVxMax, "m/s; the Go1 does not move below 0.2 and trots forward at most 1.5");
        v.range(prefix + "standoff_m", g.approach.standoff_m, 0.5, 25.0,
                "m; closer than 0.5 m the robot would bump into the user");
        if (g.approach.standoff_m >= config.user.max_range_m) {
          v.fail(prefix + "standoff_m", "= " + formatNumber(g.approach.standoff_m) +
                                            " must be below user.max_range_m = " + formatNumber(config.user.max_range_m));
        }
        v.positive(prefix + "yaw_gain", g.approach.yaw_gain, 20.0, "rad/s per rad of bearing");
        v.positive(prefix + "max_yaw_speed", g.approach.max_yaw_speed, yaw_limit,
                   "rad/s, the Go1 limit of this gait");
        v.positive(prefix + "max_duration_s", g.approach.max_duration_s, 600.0, "s");
        break;
      case BehaviorKind::Keep:
      case BehaviorKind::Halt:
      case BehaviorKind::LieDown:
        break;
    }
  }
  // Stop must stay a way to halt the robot; remapping it to a motion would turn the one safe
  // gesture into a hazard.
  if (config.response(Gesture::Stop).kind != BehaviorKind::Halt) {
    v.fail("gestures.stop.behavior", "= '" + std::string(behaviorKindName(config.response(Gesture::Stop).kind)) +
                                         "' must be halt: the stop gesture always stops the robot");
  }
}

BehaviorConfig parseBehaviorConfig(std::string_view yaml_text, const std::string& source) {
  BehaviorConfig config = defaultBehaviorConfig();
  const YamlReader reader(source);
  YAML::Node root;
  try {
    root = YAML::Load(std::string(yaml_text));
  } catch (const YAML::Exception& e) {
    throw Error(source + ": not valid YAML: " + e.what());
  }
  if (root.IsNull()) {  // an empty file means "all defaults"
    validateBehaviorConfig(config, source);
    return config;
  }
  try {
    reader.requireMap(root, "");
    reader.rejectUnknownKeys(root, "",
                             {"rate_hz", "start_enabled", "gesture_timeout_s", "max_gesture_age_s",
                              "max_future_stamp_s", "recognition", "user", "posture", "robot", "gestures"});
    reader.readDouble(root, "", "rate_hz", config.rate_hz);
    reader.readBool(root, "", "start_enabled", config.start_enabled);
    reader.readDouble(root, "", "gesture_timeout_s", config.gesture_timeout_s);
    reader.readDouble(root, "", "max_gesture_age_s", config.max_gesture_age_s);
    reader.readDouble(root, "", "max_future_stamp_s", config.max_future_stamp_s);

    if (const YAML::Node node = root["recognition"]) {
      reader.requireMap(node, "recognition");
      reader.rejectUnknownKeys(node, "recognition",
                               {"confidence_threshold", "agreement_k", "agreement_n", "release_frames",
                                "require_onset"});
      reader.readDouble(node, "recognition", "confidence_threshold", config.recognition.confidence_threshold);
      reader.readInt(node, "recognition", "agreement_k", config.recognition.agreement_k);
      reader.readInt(node, "recognition", "agreement_n", config.recognition.agreement_n);
      reader.readInt(node, "recognition", "release_frames", config.recognition.release_frames);
      reader.readBool(node, "recognition", "require_onset", config.recognition.require_onset);
    }
    if (const YAML::Node node = root["user"]) {
      reader.requireMap(node, "user");
      reader.rejectUnknownKeys(node, "user", {"max_range_m", "max_bearing_rad"});
      reader.readDouble(node, "user", "max_range_m", config.user.max_range_m);
      reader.readDouble(node, "user", "max_bearing_rad", config.user.max_bearing_rad);
    }
    if (const YAML::Node node = root["posture"]) {
      reader.requireMap(node, "posture");
      reader.rejectUnknownKeys(node, "posture", {"lie_down_time_s", "stand_up_time_s"});
      reader.readDouble(node, "posture", "lie_down_time_s", config.lie_down_time_s);
      reader.readDouble(node, "posture", "stand_up_time_s", config.stand_up_time_s);
    }
    if (const YAML::Node node = root["robot"]) {
      reader.requireMap(node, "robot");
      reader.rejectUnknownKeys(node, "robot", {"gait_type", "body_height", "foot_raise_height"});
      int gait = static_cast<int>(config.robot.gait);
      reader.readInt(node, "robot", "gait_type", gait);
      if (gait < 0 || gait > 255) reader.fail("robot.gait_type", "= " + std::to_string(gait) + " is not a gait");
      config.robot.gait = static_cast<Go1Gait>(gait);
      reader.readDouble(node, "robot", "body_height", config.robot.body_height);
      reader.readDouble(node, "robot", "foot_raise_height", config.robot.foot_raise_height);
    }
    if (const YAML::Node node = root["gestures"]) {
      reader.requireMap(node, "gestures");
      for (const auto& item : node) {
        const std::string name = reader.readString(item.first, "gestures.<key>");
        const auto gesture = gestureFromName(name);
        if (!gesture) {
          reader.fail("gestures." + name,
                      "is not a gesture name (expected " + gestureNameList() + ")");
        }
        parseGestureResponse(reader, item.second, "gestures." + name, config.response(*gesture));
      }
    }
  } catch (const YAML::Exception& e) {
    // Any structural oddity yaml-cpp itself rejects while we walk the tree (e.g. an aliased key).
    throw Error(source + ": unexpected YAML structure: " + e.what());
  }
  validateBehaviorConfig(config, source);
  return config;
}

BehaviorConfig loadBehaviorConfig(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw Error("behaviour config '" + path + "' cannot be opened");
  std::ostringstream text;
  text << in.rdbuf();
  if (in.bad()) throw Error("behaviour config '" + path + "' cannot be read");
  return parseBehaviorConfig(text.str(), "behaviour config '" + path + "'");
}

}  // namespace urgr
