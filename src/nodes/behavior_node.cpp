// behavior_node: urgr/gesture -> Go1 high-level commands, through the core BehaviorStateMachine.
// This file only translates messages, parameters and time; every decision is in src/core/behavior.cpp.
//
// Streams high_cmd, cmd_vel and behavior/state at the configured rate, always: the Go1 bridge repeats
// the last command it received forever, so silence would keep the robot walking. Time for the state
// machine's timers is the steady clock (immune to clock jumps and to a paused /clock); ROS time (sim
// time with a bag) is only passed along with each gesture's stamp, to judge how old the gesture is.
#include <signal.h>

#include <chrono>
#include <cmath>
#include <exception>
#include <string>

#include <geometry_msgs/Twist.h>
#include <ros/callback_queue.h>
#include <ros/ros.h>
#include <std_msgs/Bool.h>
#include <std_srvs/SetBool.h>

#include "behavior_go1_msgs.hpp"
#include "ros_params.hpp"
#include "urgr/BehaviorState.h"
#include "urgr/GestureStamped.h"
#include "urgr/behavior.hpp"
#include "urgr/behavior_input.hpp"
#include "urgr/error.hpp"

namespace {

volatile sig_atomic_t g_shutdown_requested = 0;
void onSigint(int) { g_shutdown_requested = 1; }

double steadyNow() {
  return std::chrono::duration<double>(std::chrono::steady_clock::now().time_since_epoch()).count();
}

urgr::BehaviorConfig loadConfig(const ros::NodeHandle& pnh) {
  const std::string path = urgr_ros::param(pnh, "config_file", "");
  urgr::BehaviorConfig config;
  std::string source;
  if (path.empty()) {
    ROS_WARN("behavior: ~config_file is not set; using the built-in defaults (config/behavior.yaml)");
    config = urgr::defaultBehaviorConfig();
    source = "built-in defaults";
  } else {
    config = urgr::loadBehaviorConfig(path);
    source = "behaviour config '" + path + "'";
  }
  // Launch-file overrides, validated like the file itself.
  if (pnh.hasParam("start_enabled")) config.start_enabled = urgr_ros::param(pnh, "start_enabled", false);
  if (pnh.hasParam("rate")) config.rate_hz = urgr_ros::param(pnh, "rate", config.rate_hz);
  urgr::validateBehaviorConfig(config, source + " with ~rate/~start_enabled (rate_hz = ~rate)");
  return config;
}

class BehaviorNode {
 public:
  BehaviorNode(ros::NodeHandle& nh, ros::NodeHandle& pnh, const urgr::BehaviorConfig& config)
      : machine_(config, steadyNow()), frame_id_(urgr_ros::param(pnh, "frame_id", "base_link")) {
    high_cmd_pub_ = nh.advertise<urgr_ros::HighCmdMsg>("high_cmd", 10);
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
    ROS_INFO("behavior: streaming high_cmd/cmd_vel/behavior/state at %.0f Hz, gesture timeout %.2f s, "
             "motion %s",
             config.rate_hz, config.gesture_timeout_s,
             config.start_enabled ? "ENABLED (start_enabled)" : "disabled until behavior/enable");
  }

  /// The last words of the node: a stop, repeated so that a lossy link still delivers one.
  void publishFinalStop() {
    for (int i = 0; i < 5; ++i) {
      publish(urgr::Go1Command{});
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
    urgr::Go1Command command;  // a stop, unless the state machine says otherwise
    try {
      machine_.observeRosTime(ros::Time::now().toSec(), steadyNow());
      command = machine_.update(steadyNow());
    } catch (const std::exception& e) {
      machine_.setFault(std::string("exception in the state machine: ") + e.what(), steadyNow());
      command = urgr::Go1Command{};
    }
    logTransitions();
    publish(command);
  }

  void publish(const urgr::Go1Command& command) {
    high_cmd_pub_.publish(urgr_ros::toHighCmd<urgr_ros::HighCmdMsg>(command));
    geometry_msgs::Twist twist;
    if (command.mode == urgr::Go1Mode::Walk) {
      twist.linear.x = command.vx;
      twist.linear.y = command.vy;
      twist.angular.z = command.yaw_speed;
    }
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
  urgr::BehaviorConfig config;
  try {
    config = loadConfig(pnh);
  } catch (const std::exception& e) {
    ROS_FATAL("behavior: refusing to start: %s", e.what());
    return 1;
  }
  BehaviorNode node(nh, pnh, config);
  while (ros::ok() && !g_shutdown_requested) {
    ros::getGlobalCallbackQueue()->callAvailable(ros::WallDuration(0.005));
  }
  if (ros::ok()) node.publishFinalStop();
  ros::shutdown();
  return 0;
}
