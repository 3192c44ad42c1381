// Robot adapters: a robot-neutral MotionIntent in, one robot's command out, inside that robot's ranges.
// The behaviour state machine knows no robot; everything that is a robot's own (maximum speeds, tilt
// range, modes, gaits) lives in its adapter: it checks the behaviour config against the robot's limits
// at start, and clamps every command it makes.
//
// Adapters are made by name from a registry (robot.adapter in the behaviour config). Adding a robot:
// one file in src/core/behavior/robot_adapters/ with its RobotAdapter and a factory, registered there
// with URGR_REGISTER_ROBOT_ADAPTER. Its parameters are the numbers under robot.<name> in the config.
//
// A robot command is one of the message kinds the behaviour node knows how to publish (RobotCommand):
// a Go1 HighCmd (high_cmd) or a body velocity (cmd_vel, geometry_msgs/Twist). A robot with another
// message kind adds an alternative there and its publisher in the node.
#pragma once

#include <functional>
#include <map>
#include <memory>
#include <set>
#include <string>
#include <variant>
#include <vector>

#include "urgr/common/registry.hpp"
#include "urgr/robot/behavior_command.hpp"
#include "urgr/behavior/behavior_config.hpp"
#include "urgr/behavior/motion_intent.hpp"

namespace urgr {

using RobotCommand = std::variant<Go1Command, BodyVelocity>;

class RobotAdapter {
 public:
  virtual ~RobotAdapter() = default;

  /// The registry name ("go1", "cmd_vel").
  virtual std::string name() const = 0;

  /// Throws urgr::Error (prefixed with `source`, naming the key) when the behaviour asks for more than
  /// the robot can do: a speed above its maximum, a tilt outside its range.
  virtual void checkBehavior(const BehaviorConfig& config, const std::string& source) const = 0;

  /// The robot's command for `intent`, every value inside the robot's ranges; a non-finite value
  /// becomes zero, so that a numeric fault upstream never reaches the robot.
  virtual RobotCommand command(const MotionIntent& intent) = 0;

  /// The command that stops the robot: streamed on a fault, an exception, and at shutdown.
  virtual RobotCommand stopCommand() const = 0;

  /// Lines for the log since the last call (e.g. a posture this robot cannot take, said once).
  std::vector<std::string> takeNotes();

 protected:
  /// Queues `text` for the log the first time `key` is noted, never again.
  void noteOnce(const std::string& key, const std::string& text);

 private:
  std::set<std::string> noted_;
  std::vector<std::string> notes_;
};

/// An adapter's parameters (robot.<adapter> in the config) as its factory reads them: every read names
/// the key in full, unknown keys are errors (a typo must not fall back to a default).
class AdapterParamReader {
 public:
  AdapterParamReader(const AdapterParams& params, std::string source, std::string prefix);

  /// The value of `key`, or `fallback` when unset; an Error unless lo <= value <= hi.
  double number(const std::string& key, double fallback, double lo, double hi, const std::string& why) const;
  /// The same for an integer.
  int integer(const std::string& key, int fallback, int lo, int hi, const std::string& why) const;
  /// An Error for the first key not in `known`.
  void rejectUnknown(const std::set<std::string>& known) const;

  const std::string& source() const { return source_; }
  /// "robot.go1.gait_type" for "gait_type".
  std::string key(const std::string& name) const { return prefix_ + "." + name; }

 private:
  const AdapterParams& params_;
  std::string source_;
  std::string prefix_;
};

/// Throws urgr::Error "<source>: '<key>' = <value> is out of range [lo, hi] (why)" unless lo <= value <= hi.
void requireInRange(const std::string& source, const std::string& key, double value, double lo, double hi,
                    const std::string& why);
/// The same for 0 < value <= hi ("must be > 0 and <= hi").
void requirePositive(const std::string& source, const std::string& key, double value, double hi,
                     const std::string& why);

class RobotAdapterRegistry {
 public:
  using Factory = std::function<std::unique_ptr<RobotAdapter>(const AdapterParamReader& params)>;

  /// Registers `factory` under `name`; a name registered twice is an Error.
  void add(const std::string& name, Factory factory);
  bool contains(const std::string& name) const { return factories_.contains(name); }
  std::vector<std::string> names() const { return factories_.names(); }

  /// The adapter `name` made with `params` (keys named robot.<name>.<key> in errors, after `source`).
  /// An unknown name is an Error listing the registered ones.
  std::unique_ptr<RobotAdapter> create(const std::string& name, const AdapterParams& params,
                                       const std::string& source) const;

 private:
  Registry<Factory> factories_{"robot adapter"};
};

/// The registry the behaviour config and node use: every adapter file's (go1, cmd_vel), and whatever a
/// program adds. Built on first use, so adapter files may register during static initialisation.
RobotAdapterRegistry& robotAdapters();

/// The adapter config.robot names, made with its parameters and checked against the behaviour; every
/// other robot.<name> block present is made too, so that its typos are errors. Throws urgr::Error.
std::unique_ptr<RobotAdapter> makeRobotAdapter(const BehaviorConfig& config, const std::string& source);

}  // namespace urgr

#define URGR_ROBOT_ADAPTER_CONCAT_(a, b) a##b
#define URGR_ROBOT_ADAPTER_NAME_(line) URGR_ROBOT_ADAPTER_CONCAT_(urgr_robot_adapter_registered_, line)
/// Registers the factory that follows `name` in robotAdapters() at static initialisation; use at
/// namespace scope in the adapter's own file.
#define URGR_REGISTER_ROBOT_ADAPTER(name, ...)                                                       \
  namespace {                                                                                       \
  [[maybe_unused]] const bool URGR_ROBOT_ADAPTER_NAME_(__LINE__) =                                  \
      (::urgr::robotAdapters().add(name, __VA_ARGS__), true);                                       \
  }
