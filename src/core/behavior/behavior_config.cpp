#include "urgr/behavior/behavior_config.hpp"

#include <yaml-cpp/yaml.h>

#include <cmath>
#include <fstream>
#include <set>
#include <sstream>

#include "urgr/common/error.hpp"
#include "urgr/behavior/robot_adapter.hpp"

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
  v.range("rate_hz", config.rate_hz, 1.0, 500.0, "Hz of the command stream");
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

  // The behaviour's own bounds; what the robot can do is its adapter's check (makeRobotAdapter below).
  for (Gesture gesture : kAllGestures) {
    const GestureResponse& g = config.response(gesture);
    const std::string prefix = "gestures." + std::string(gestureName(gesture)) + ".";
    switch (g.kind) {
      case BehaviorKind::SideStep:
        v.positive(prefix + "speed_mps", g.side_step.speed_mps, 10.0, "m/s");
        v.positive(prefix + "duration_s", g.side_step.duration_s, 60.0, "s");
        break;
      case BehaviorKind::Tilt:
        v.range(prefix + "pitch_rad", g.tilt.pitch_rad, -1.5, 1.5, "rad of body pitch");
        if (g.tilt.pitch_rad == 0.0) v.fail(prefix + "pitch_rad", "= 0 would not tilt at all");
        v.positive(prefix + "hold_s", g.tilt.hold_s, 60.0, "s");
        break;
      case BehaviorKind::Approach:
        v.positive(prefix + "speed_mps", g.approach.speed_mps, 10.0, "m/s");
        v.range(prefix + "standoff_m", g.approach.standoff_m, 0.5, 25.0,
                "m; closer than 0.5 m the robot would bump into the user");
        if (g.approach.standoff_m >= config.user.max_range_m) {
          v.fail(prefix + "standoff_m", "= " + formatNumber(g.approach.standoff_m) +
                                            " must be below user.max_range_m = " + formatNumber(config.user.max_range_m));
        }
        v.positive(prefix + "yaw_gain", g.approach.yaw_gain, 20.0, "rad/s per rad of bearing");
        v.positive(prefix + "max_yaw_speed", g.approach.max_yaw_speed, 20.0, "rad/s");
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
  makeRobotAdapter(config, source);
}

namespace {

std::vector<std::string> splitKey(std::string_view key) {
  std::vector<std::string> parts;
  std::size_t start = 0;
  while (true) {
    const std::size_t dot = key.find('.', start);
    parts.emplace_back(key.substr(start, dot == std::string_view::npos ? std::string_view::npos : dot - start));
    if (dot == std::string_view::npos) return parts;
    start = dot + 1;
  }
}

// The map that holds the last part of `parts`, or an invalid node when a map on the way is missing.
YAML::Node parentOf(const YAML::Node& root, const std::vector<std::string>& parts, bool create) {
  YAML::Node node = root;
  for (std::size_t i = 0; i + 1 < parts.size(); ++i) {
    if (!node.IsMap()) return YAML::Node(YAML::NodeType::Undefined);
    YAML::Node child = node[parts[i]];
    if (!child) {
      if (!create) return YAML::Node(YAML::NodeType::Undefined);
      node[parts[i]] = YAML::Node(YAML::NodeType::Map);
      child.reset(node[parts[i]]);
    }
    node.reset(child);
  }
  return node.IsMap() ? node : YAML::Node(YAML::NodeType::Undefined);
}

struct AppliedRename {
  std::string old_key;
  std::string new_key;
};

// Moves each old key to its new name (the old value wins over a new one beside it).
std::vector<AppliedRename> applyRenames(YAML::Node& root, std::vector<std::string>* deprecations) {
  std::vector<AppliedRename> applied;
  for (const RenamedKey& rename : renamedBehaviorKeys()) {
    const auto old_parts = splitKey(rename.old_key);
    YAML::Node old_parent = parentOf(root, old_parts, false);
    if (!old_parent || !old_parent[old_parts.back()]) continue;
    const YAML::Node value = YAML::Clone(old_parent[old_parts.back()]);
    const auto new_parts = splitKey(rename.new_key);
    YAML::Node new_parent = parentOf(root, new_parts, true);
    if (!new_parent) continue;  // a scalar where a map belongs: the parser names it
    std::string note = "'" + std::string(rename.old_key) + "' is deprecated: use '" + std::string(rename.new_key) + "'";
    if (const YAML::Node existing = new_parent[new_parts.back()]) {
      note += " (its value " + (value.IsScalar() ? value.Scalar() : std::string("<non-scalar>")) + " replaces '" +
              std::string(rename.new_key) + "' = " +
              (existing.IsScalar() ? existing.Scalar() : std::string("<non-scalar>")) + ")";
    }
    new_parent[new_parts.back()] = value;
    old_parent.remove(old_parts.back());
    if (deprecations) deprecations->push_back(note);
    applied.push_back({std::string(rename.old_key), std::string(rename.new_key)});
  }
  return applied;
}

// An error about a renamed key names it as the user wrote it, too.
Error withOldNames(const Error& error, const std::vector<AppliedRename>& applied) {
  std::string message = error.what();
  for (const AppliedRename& rename : applied) {
    if (message.find("'" + rename.new_key + "'") != std::string::npos) {
      message += " (set as '" + rename.old_key + "', its deprecated name)";
    }
  }
  return Error(message);
}

}  // namespace

const std::vector<RenamedKey>& renamedBehaviorKeys() {
  static const std::vector<RenamedKey> renamed = {
      {"rate", "rate_hz"},                    // behavior_node ~rate
      {"behavior_rate", "rate_hz"},           // behavior.launch arg
      {"enable_on_start", "start_enabled"},   // behavior.launch arg
      {"robot.gait_type", "robot.go1.gait_type"},
      {"robot.body_height", "robot.go1.body_height"},
      {"robot.foot_raise_height", "robot.go1.foot_raise_height"},
  };
  return renamed;
}

BehaviorConfig parseBehaviorConfig(std::string_view yaml_text, const std::string& source,
                                   std::vector<std::string>* deprecations) {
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
  std::vector<AppliedRename> renamed;
  try {
    reader.requireMap(root, "");
    renamed = applyRenames(root, deprecations);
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
      // robot.adapter names the adapter; robot.<adapter> holds its numbers, read by the adapter itself.
      reader.requireMap(node, "robot");
      std::set<std::string> allowed = {"adapter"};
      for (const std::string& name : robotAdapters().names()) allowed.insert(name);
      reader.rejectUnknownKeys(node, "robot", allowed);
      if (node["adapter"]) config.robot.adapter = reader.readString(node["adapter"], "robot.adapter");
      for (const auto& item : node) {
        const std::string name = item.first.Scalar();
        if (name == "adapter") continue;
        const std::string prefix = "robot." + name;
        reader.requireMap(item.second, prefix);
        AdapterParams& params = config.robot.params[name];
        for (const auto& param : item.second) {
          if (!param.first.IsScalar()) reader.fail(prefix + ".<key>", "keys must be plain names");
          const std::string key = param.first.Scalar();
          double value = 0.0;
          reader.readDouble(item.second, prefix, key.c_str(), value);
          params[key] = value;
        }
      }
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
  } catch (const Error& e) {
    throw withOldNames(e, renamed);
  }
  try {
    validateBehaviorConfig(config, source);
  } catch (const Error& e) {
    throw withOldNames(e, renamed);
  }
  return config;
}

BehaviorConfig loadBehaviorConfig(const std::string& path, std::vector<std::string>* deprecations) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw Error("behaviour config '" + path + "' cannot be opened");
  std::ostringstream text;
  text << in.rdbuf();
  if (in.bad()) throw Error("behaviour config '" + path + "' cannot be read");
  return parseBehaviorConfig(text.str(), "behaviour config '" + path + "'", deprecations);
}

}  // namespace urgr
