// behavior_node: urgr/gesture -> robot commands, through the core BehaviorStateMachine and the robot
// adapter its parameters name (~robot/adapter: go1 -> high_cmd + cmd_vel, cmd_vel -> cmd_vel only).
// This file only translates messages, parameters and time; every decision is in src/core/behavior/behavior.cpp,
// every robot limit in the adapter (src/core/*_adapter.cpp).
//
// Parameters: the node's private namespace, read as one tree with the core's parser (the keys of
// config/behavior.yaml, which launch/behavior.launch loads there), so `rosparam get` shows them.
//
// Streams the robot's command and behavior/state at the configured rate, always: the Go1 bridge repeats
// the last command it received forever, so silence would keep the robot walking. Time for the state
// machine's timers is the steady clock (immune to clock jumps and to a paused /clock); ROS time (sim
// time with a bag) is only passed along with each gesture's stamp, to judge how old the gesture is.
#include <signal.h>

#include <chrono>
#include <cmath>
#include <exception>
#include <set>
#include <memory>
#include <string>
#include <type_traits>
#include <variant>

#include <geometry_msgs/Twist.h>
#include <ros/callback_queue.h>
#include <ros/ros.h>
#include <std_msgs/Bool.h>
#include <std_srvs/SetBool.h>

#include "urgr_ros/behavior_go1_msgs.hpp"
#include "urgr_ros/param_tree.hpp"
#include "urgr_ros/ros_params.hpp"
#include "urgr/BehaviorState.h"
#include "urgr/GestureStamped.h"
#include "urgr/behavior/behavior.hpp"
#include "urgr/behavior/behavior_input.hpp"
#include "urgr/common/error.hpp"
#include "urgr/behavior/robot_adapter.hpp"

namespace {

volatile sig_atomic_t g_shutdown_requested = 0;
void onSigint(int) { g_shutdown_requested = 1; }

double steadyNow() {
  return std::chrono::duration<double>(std::chrono::steady_clock::now().time_since_epoch()).count();
}

// Private parameters of the node itself, not of the behaviour.
const std::set<std::string> kNodeParams = {"config_file", "frame_id"};

struct LoadedConfig {
  urgr::BehaviorConfig config;
  std::unique_ptr<urgr::RobotAdapter> adapter;
};

// The private namespace through the core's parser: its defaults, renamed keys and checks. A bad value
// throws urgr::Error naming the key and the value, and the node never starts: the robot stays stopped.
LoadedConfig loadConfig(const ros::NodeHandle& pnh) {
  const std::string ns = pnh.getNamespace();
  YAML::Node tree = urgr_ros::paramTree(ns, kNodeParams);
  std::string source = "parameters of " + ns;
  const std::string path = urgr_ros::param(pnh, "config_file", "");
  if (!path.empty()) {
    ROS_WARN("behavior: ~config_file is deprecated: load the file onto the parameter server instead "
             "(<rosparam command=\"load\"> inside the node, as launch/behavior.launch does); its values are "
             "read under the parameters set in %s", ns.c_str());
    urgr::loadBehaviorConfig(path);  // the file on its own first, so that its errors name it
    tree = urgr_ros::overlayTree(YAML::LoadFile(path), tree);
    source = "behaviour config '" + path + "' with the " + source;
  } else if (tree.size() == 0) {
    ROS_WARN("behavior: no parameters in %s; using the built-in defaults (the values of config/behavior.yaml)",
             ns.c_str());
  }
  std::vector<std::string> deprecations;
  LoadedConfig loaded;
  loaded.config = urgr::parseBehaviorConfig(YAML::Dump(tree), source, &deprecations);
  for (const std::string& line : deprecations) {
    ROS_WARN("behavior: %s: %s (docs/PARAMETERS.md lists the renamed parameters)", ns.c_str(), line.c_str());
  }
  loaded.adapter = urgr::makeRobotAdapter(loaded.config, source);
  return loaded;
}

class BehaviorNode {
 public:
  BehaviorNode(ros::NodeHandle& nh, ros::NodeHandle& pnh, LoadedConfig loaded)
      : machine_(loaded.config, steadyNow()),
        adapter_(std::move(loaded.adapter)),
        frame_id_(urgr_ros::param(pnh, "frame_id", "base_link")) {
    const urgr::BehaviorConfig& config = loaded.config;
    // The Go1 takes high_cmd; cmd_vel mirrors its walking velocity for tools that read a Twist.
    if (std::holds_alternative<urgr::Go1Command>(adapter_->stopCommand())) {
      high_cmd_pub_ = nh.advertise<urgr_ros::HighCmdMsg>("high_cmd", 10);
    }
    cmd_vel_pub_ = nh.advertise<geometry_msgs::Twist>("cmd_vel", 10);
    state_pub_ = nh.advertise<urgr::BehaviorState>("behavior/state", 10);
    // A queue of 30: every recognizer frame counts in the k-of-n vote, none may be dropped.
    gesture_sub_ = nh.subscribe("urgr/gesture", 30, &BehaviorNode::onGesture, this);
    estop_sub_ = nh.subscribe("behavior/estop", 10, &BehaviorNode::onEstop, this);
    enable_srv_ = nh.advertiseService("behavior/enable", &BehaviorNode::onEnable, this);
    stream_timer_ = nh.createSteadyTimer(ros::WallDuration(1.0 / config.rate_hz), &BehaviorNode::onTick, this);
    // Fires gesture_timeout_s after the last gesture, so the stop goes out at the deadline instead of
    // up to one stream period later.
    watchdog_timer_ = nh.createSteadyTimer(ros::WallDuration(config.gesture_timeout_s), &BehaviorNode::onTick,
                                           this, /*oneshot=*/true, /*autostart=*/false);
    logTransitions();
    ROS_INFO("behavior: robot adapter '%s', streaming %s/behavior/state at %.0f Hz, gesture timeout %.2f s, "
             "motion %s",
             adapter_->name().c_str(), high_cmd_pub_ ? "high_cmd/cmd_vel" : "cmd_vel", config.rate_hz,
             config.gesture_timeout_s, config.start_enabled ? "ENABLED (start_enabled)" : "disabled until behavior/enable");
  }

  /// The last words of the node: a stop, repeated so that a lossy link still delivers one.
  void publishFinalStop() {
    for (int i = 0; i < 5; ++i) {
      publish(adapter_->stopCommand());
      ros::WallDuration(0.01).sleep();
    }
  }

 private:
  void onGesture(const urgr::GestureStamped::ConstPtr& msg) {
    const double now = steadyNow();
    try {
      // Every field is checked in the core (behavior_input.hpp); a bad one is a fault: stop, disable.
      urgr::GestureMessage message;
      message.gesture = msg->gesture;
      message.gesture_name = msg->gesture_name;
      message.confidence = msg->confidence;
      message.probabilities.assign(msg->probabilities.begin(), msg->probabilities.end());
      message.user_found = msg->user_found;
      message.user_id = msg->user_id;
      message.arm = msg->arm;
      message.distance_m = msg->distance;
      message.distance_is_upper_bound = msg->distance_is_upper_bound;
      message.bearing_rad = msg->bearing;
      const urgr::GestureMessageCheck checked = urgr::checkGestureMessage(message, machine_.config());
      if (!checked.ok()) {
        ROS_WARN_THROTTLE(5, "behavior: %s", checked.describe().c_str());
        machine_.setFault(checked.describe(), now);
      } else {
        if (msg->user_found && msg->user_id < 0 && machine_.config().recognition.require_onset) {
          ROS_WARN_THROTTLE(10, "behavior: a GestureStamped with a user carries no user_id (%d): with "
                                "recognition.require_onset no gesture of it can act", msg->user_id);
        }
        const auto check = machine_.observeStamped(*checked.observation, msg->header.stamp.toSec(),
                                                   ros::Time::now().toSec(), now);
        if (check.verdict != urgr::StampVerdict::Fresh) {
          ROS_WARN_THROTTLE(5, "behavior: %s", urgr::describeStampCheck(check, machine_.config()).c_str());
          logTransitions();
          return;  // an ignored gesture is silence: the watchdog keeps its deadline
        }
      }
      watchdog_timer_.stop();
      watchdog_timer_.setPeriod(ros::WallDuration(machine_.config().gesture_timeout_s));
      watchdog_timer_.start();
    } catch (const std::exception& e) {
      machine_.setFault(std::string("exception while handling a gesture: ") + e.what(), now);
    }
    logTransitions();
  }

  void onEstop(const std_msgs::Bool::ConstPtr& msg) {
    machine_.setEstop(msg->data, steadyNow());
    logTransitions();
    publishCurrent();  // an e-stop must not wait for the next tick
  }

  bool onEnable(std_srvs::SetBool::Request& request, std_srvs::SetBool::Response& response) {
    response.success = machine_.setEnabled(request.data, steadyNow(), response.message);
    logTransitions();
    return true;
  }

  void onTick(const ros::SteadyTimerEvent&) { publishCurrent(); }

  void publishCurrent() {
    urgr::RobotCommand command = adapter_->stopCommand();  // a stop, unless the state machine says otherwise
    try {
      machine_.observeRosTime(ros::Time::now().toSec(), steadyNow());
      const urgr::MotionIntent intent = machine_.update(steadyNow());
      try {
        command = adapter_->command(intent);
      } catch (const std::exception& e) {
        machine_.setFault(std::string("exception in the robot adapter '") + adapter_->name() + "': " + e.what(),
                          steadyNow());
        command = adapter_->stopCommand();
      }
    } catch (const std::exception& e) {
      machine_.setFault(std::string("exception in the state machine: ") + e.what(), steadyNow());
      command = adapter_->stopCommand();
    }
    for (const std::string& note : adapter_->takeNotes()) ROS_INFO("behavior: %s", note.c_str());
    logTransitions();
    publish(command);
  }

  void publish(const urgr::RobotCommand& command) {
    geometry_msgs::Twist twist;
    std::visit(
        [&](const auto& c) {
          using T = std::decay_t<decltype(c)>;
          if constexpr (std::is_same_v<T, urgr::Go1Command>) {
            if (high_cmd_pub_) high_cmd_pub_.publish(urgr_ros::toHighCmd<urgr_ros::HighCmdMsg>(c));
            if (c.mode == urgr::Go1Mode::Walk) {
              twist.linear.x = c.vx;
              twist.linear.y = c.vy;
              twist.angular.z = c.yaw_speed;
            }
          } else {
            twist.linear.x = c.vx;
            twist.linear.y = c.vy;
            twist.angular.z = c.yaw_rate;
          }
        },
        command);
    cmd_vel_pub_.publish(twist);

    const double now = steadyNow();
    urgr::BehaviorState state;
    state.header.stamp = ros::Time::now();
    state.header.frame_id = frame_id_;
    state.state = machine_.stateName();
    state.last_gesture = machine_.lastGesture();
    state.cause = machine_.lastCause();
    state.motion_enabled = machine_.motionEnabled();
    state.estop = machine_.estopActive();
    state.state_age = static_cast<float>(machine_.stateAge(now));
    state_pub_.publish(state);
  }

  void logTransitions() {
    for (const auto& t : machine_.takeTransitions()) {
      if (t.quiet) continue;  // a repeat, counted in the next line of its kind
      if (t.from == t.to) {
        ROS_INFO("behavior: [%s] %s", t.to.c_str(), t.cause.c_str());
      } else {
        ROS_INFO("behavior: %s -> %s: %s", t.from.empty() ? "(start)" : t.from.c_str(), t.to.c_str(),
                 t.cause.c_str());
      }
    }
  }

  urgr::BehaviorStateMachine machine_;
  std::unique_ptr<urgr::RobotAdapter> adapter_;
  std::string frame_id_;
  ros::Publisher high_cmd_pub_, cmd_vel_pub_, state_pub_;
  ros::Subscriber gesture_sub_, estop_sub_;
  ros::ServiceServer enable_srv_;
  ros::SteadyTimer stream_timer_, watchdog_timer_;
};

}  // namespace

int main(int argc, char** argv) {
  // Our own SIGINT handler: the node must publish its stop before roscpp shuts the publishers down.
  ros::init(argc, argv, "behavior_node", ros::init_options::NoSigintHandler);
  signal(SIGINT, onSigint);
  signal(SIGTERM, onSigint);
  ros::NodeHandle nh;
  ros::NodeHandle pnh("~");
  LoadedConfig loaded;
  try {
    loaded = loadConfig(pnh);
  } catch (const std::exception& e) {
    ROS_FATAL("behavior: refusing to start: %s", e.what());
    return 1;
  }
  BehaviorNode node(nh, pnh, std::move(loaded));
  while (ros::ok() && !g_shutdown_requested) {
    ros::getGlobalCallbackQueue()->callAvailable(ros::WallDuration(0.005));
  }
  if (ros::ok()) node.publishFinalStop();
  ros::shutdown();
  return 0;
}
