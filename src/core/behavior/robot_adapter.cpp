#include "urgr/behavior/robot_adapter.hpp"

#include <cmath>
#include <sstream>

#include "urgr/common/error.hpp"

namespace urgr {
namespace {

std::string formatNumber(double value) {
  std::ostringstream out;
  out << value;
  return out.str();
}

}  // namespace

std::string_view postureIntentName(PostureIntent posture) {
  switch (posture) {
    case PostureIntent::Stand: return "stand";
    case PostureIntent::Tilt: return "tilt";
    case PostureIntent::LieDown: return "lie_down";
    case PostureIntent::StandUp: return "stand_up";
  }
  return "unknown";
}

// ------------------------------------------------------------------------------------- RobotAdapter

std::vector<std::string> RobotAdapter::takeNotes() {
  std::vector<std::string> out;
  out.swap(notes_);
  return out;
}

void RobotAdapter::noteOnce(const std::string& key, const std::string& text) {
  if (noted_.insert(key).second) notes_.push_back(text);
}

// ------------------------------------------------------------------------------ AdapterParamReader

AdapterParamReader::AdapterParamReader(const AdapterParams& params, std::string source, std::string prefix)
    : params_(params), source_(std::move(source)), prefix_(std::move(prefix)) {}

double AdapterParamReader::number(const std::string& name, double fallback, double lo, double hi,
                                  const std::string& why) const {
  const auto it = params_.find(name);
  if (it == params_.end()) return fallback;
  requireInRange(source_, key(name), it->second, lo, hi, why);
  return it->second;
}

int AdapterParamReader::integer(const std::string& name, int fallback, int lo, int hi, const std::string& why) const {
  const double value = number(name, fallback, lo, hi, why);
  if (value != std::floor(value)) {
    throw Error(source_ + ": '" + key(name) + "' must be an integer, got '" + formatNumber(value) + "'");
  }
  return static_cast<int>(value);
}

void AdapterParamReader::rejectUnknown(const std::set<std::string>& known) const {
  for (const auto& [name, value] : params_) {
    if (known.count(name) > 0) continue;
    std::string list;
    for (const auto& k : known) list += (list.empty() ? "" : ", ") + k;
    throw Error(source_ + ": '" + key(name) + "' is not a known key (expected one of: " + list + ")");
  }
}

void requireInRange(const std::string& source, const std::string& key, double value, double lo, double hi,
                    const std::string& why) {
  if (!(value >= lo && value <= hi)) {
    throw Error(source + ": '" + key + "' = " + formatNumber(value) + " is out of range [" + formatNumber(lo) +
                ", " + formatNumber(hi) + "]" + (why.empty() ? "" : " (" + why + ")"));
  }
}

void requirePositive(const std::string& source, const std::string& key, double value, double hi,
                     const std::string& why) {
  if (!(value > 0.0 && value <= hi)) {
    throw Error(source + ": '" + key + "' = " + formatNumber(value) + " must be > 0 and <= " + formatNumber(hi) +
                (why.empty() ? "" : " (" + why + ")"));
  }
}

// ---------------------------------------------------------------------------- RobotAdapterRegistry

void RobotAdapterRegistry::add(const std::string& name, Factory factory) {
  // "adapter" is the config key beside the adapters' blocks (robot.adapter, robot.<name>).
  if (name.empty() || name == "adapter") throw Error("robot adapter name '" + name + "' is reserved");
  factories_.add(name, std::move(factory));
}

std::unique_ptr<RobotAdapter> RobotAdapterRegistry::create(const std::string& name, const AdapterParams& params,
                                                           const std::string& source) const {
  const Factory factory = factories_.find(name);
  if (!factory) {
    throw Error(source + ": 'robot.adapter' = '" + name + "' is not a robot adapter (expected one of: " +
                factories_.namesText() + ")");
  }
  std::unique_ptr<RobotAdapter> adapter = factory(AdapterParamReader(params, source, "robot." + name));
  if (!adapter) throw Error(source + ": robot adapter '" + name + "' could not be made");
  return adapter;
}

RobotAdapterRegistry& robotAdapters() {
  static RobotAdapterRegistry registry;
  return registry;
}

std::unique_ptr<RobotAdapter> makeRobotAdapter(const BehaviorConfig& config, const std::string& source) {
  const RobotAdapterRegistry& registry = robotAdapters();
  static const AdapterParams kNoParams;
  for (const auto& [name, params] : config.robot.params) {
    if (name != config.robot.adapter) registry.create(name, params, source);
  }
  const auto it = config.robot.params.find(config.robot.adapter);
  std::unique_ptr<RobotAdapter> adapter =
      registry.create(config.robot.adapter, it == config.robot.params.end() ? kNoParams : it->second, source);
  adapter->checkBehavior(config, source);
  return adapter;
}

}  // namespace urgr
