// go1_sim_node: a simulated Go1 on its high-level ROS interface, driven by high_cmd (or cmd_vel when no
// high_cmd arrives), publishing high_state, odom, the TF odom -> base_link and a robot marker.
// The model is the core urgr::Go1Sim; this file only translates messages, parameters and time.
#include <cmath>
#include <string>

#include <geometry_msgs/TransformStamped.h>
#include <geometry_msgs/Twist.h>
#include <nav_msgs/Odometry.h>
#include <ros/ros.h>
#include <tf2/LinearMath/Quaternion.h>
#include <tf2_ros/transform_broadcaster.h>
#include <visualization_msgs/Marker.h>

#include "urgr_ros/behavior_go1_msgs.hpp"
#include "urgr_ros/ros_params.hpp"
#include "urgr/common/error.hpp"
#include "urgr/robot/go1_sim.hpp"

namespace {

urgr::Go1SimParams loadParams(const ros::NodeHandle& pnh) {
  urgr::Go1SimParams p;
  p.max_linear_accel = urgr_ros::param(pnh, "max_linear_accel", p.max_linear_accel);
  p.max_yaw_accel = urgr_ros::param(pnh, "max_yaw_accel", p.max_yaw_accel);
  p.euler_rate = urgr_ros::param(pnh, "euler_rate", p.euler_rate);
  p.stand_down_time_s = urgr_ros::param(pnh, "stand_down_time", p.stand_down_time_s);
  p.stand_up_time_s = urgr_ros::param(pnh, "stand_up_time", p.stand_up_time_s);
  p.command_timeout_s = urgr_ros::param(pnh, "command_timeout", p.command_timeout_s);
  return p;
}

class Go1SimNode {
 public:
  Go1SimNode(ros::NodeHandle& nh, ros::NodeHandle& pnh)
      : sim_(loadParams(pnh)),
        odom_frame_(urgr_ros::param(pnh, "odom_frame", "odom")),
        base_frame_(urgr_ros::param(pnh, "base_frame", "base_link")) {
    const double rate = urgr_ros::param(pnh, "rate", 100.0);
    urgr_ros::requireInRange(pnh, "rate", rate, 10.0, 1000.0);
    marker_every_ = std::max(1, static_cast<int>(std::lround(rate / 10.0)));  // the marker at ~10 Hz
    high_cmd_sub_ = nh.subscribe("high_cmd", 10, &Go1SimNode::onHighCmd, this);
    cmd_vel_sub_ = nh.subscribe("cmd_vel", 10, &Go1SimNode::onCmdVel, this);
    high_state_pub_ = nh.advertise<urgr_ros::HighStateMsg>("high_state", 10);
    odom_pub_ = nh.advertise<nav_msgs::Odometry>("odom", 10);
    marker_pub_ = nh.advertise<visualization_msgs::Marker>("go1_sim/marker", 2);
    timer_ = nh.createTimer(ros::Duration(1.0 / rate), &Go1SimNode::onTimer, this);
    ROS_INFO("go1_sim: simulating a Go1 at %.0f Hz; stops by itself %.2f s after the last command",
             rate, sim_.params().command_timeout_s);
  }

 private:
  void onHighCmd(const urgr_ros::HighCmdMsg::ConstPtr& msg) {
    const double now = ros::Time::now().toSec();
    if (sim_.command(urgr_ros::fromHighCmd(*msg), msg->head[0], msg->head[1], msg->levelFlag, now)) {
      last_high_cmd_ = now;
    } else {
      ROS_WARN_THROTTLE(2.0, "go1_sim: ignoring high_cmd with head {0x%02X, 0x%02X} levelFlag 0x%02X "
                        "(a Go1 accepts only {0xFE, 0xEF} and 0xEE)",
                        msg->head[0], msg->head[1], msg->levelFlag);
    }
  }

  // cmd_vel drives the robot only while nobody sends high_cmd (e.g. teleop), like a community driver.
  void onCmdVel(const geometry_msgs::Twist::ConstPtr& msg) {
    const double now = ros::Time::now().toSec();
    if (now - last_high_cmd_ <= sim_.params().command_timeout_s) return;
    urgr::Go1Command command;
    command.mode = urgr::Go1Mode::Walk;
    command.gait = urgr::Go1Gait::Trot;
    command.vx = msg->linear.x;
    command.vy = msg->linear.y;
    command.yaw_speed = msg->angular.z;
    sim_.command(command, urgr::Go1Ranges::kHead0, urgr::Go1Ranges::kHead1, urgr::Go1Ranges::kLevelFlagHigh, now);
  }

  void onTimer(const ros::TimerEvent&) {
    const ros::Time stamp = ros::Time::now();
    sim_.step(stamp.toSec());
    const urgr::Go1SimState& s = sim_.state();
    if (s.command_timed_out && !was_timed_out_ && ticks_ > 0) {
      ROS_INFO("go1_sim: no command for %.2f s: stopping", sim_.params().command_timeout_s);
    }
    was_timed_out_ = s.command_timed_out;

    tf2::Quaternion q;
    q.setRPY(s.euler[0], s.euler[1], s.yaw + s.euler[2]);
    geometry_msgs::Quaternion orientation;
    orientation.x = q.x();
    orientation.y = q.y();
    orientation.z = q.z();
    orientation.w = q.w();

    urgr_ros::HighStateMsg state;
    state.head[0] = urgr::Go1Ranges::kHead0;
    state.head[1] = urgr::Go1Ranges::kHead1;
    state.levelFlag = urgr::Go1Ranges::kLevelFlagHigh;
    state.mode = static_cast<std::uint8_t>(s.mode);
    state.progress = static_cast<float>(s.stand_fraction);
    state.gaitType = s.mode == urgr::Go1Mode::Walk ? static_cast<std::uint8_t>(urgr::Go1Gait::Trot) : 0;
    state.footRaiseHeight = 0.08f;
    state.position[0] = static_cast<float>(s.x);
    state.position[1] = static_cast<float>(s.y);
    state.bodyHeight = static_cast<float>(s.body_height);
    state.velocity[0] = static_cast<float>(s.vx);
    state.velocity[1] = static_cast<float>(s.vy);
    state.yawSpeed = static_cast<float>(s.yaw_rate);
    state.imu.quaternion[0] = static_cast<float>(q.w());
    state.imu.quaternion[1] = static_cast<float>(q.x());
    state.imu.quaternion[2] = static_cast<float>(q.y());
    state.imu.quaternion[3] = static_cast<float>(q.z());
    state.imu.rpy[0] = static_cast<float>(s.euler[0]);
    state.imu.rpy[1] = static_cast<float>(s.euler[1]);
    state.imu.rpy[2] = static_cast<float>(std::remainder(s.yaw + s.euler[2], 2 * M_PI));
    state.imu.gyroscope[2] = static_cast<float>(s.yaw_rate);
    state.imu.accelerometer[2] = 9.81f;
    high_state_pub_.publish(state);

    nav_msgs::Odometry odom;
    odom.header.stamp = stamp;
    odom.header.frame_id = odom_frame_;
    odom.child_frame_id = base_frame_;
    odom.pose.pose.position.x = s.x;
    odom.pose.pose.position.y = s.y;
    odom.pose.pose.position.z = s.body_height;
    odom.pose.pose.orientation = orientation;
    odom.twist.twist.linear.x = s.vx;
    odom.twist.twist.linear.y = s.vy;
    odom.twist.twist.angular.z = s.yaw_rate;
    odom_pub_.publish(odom);

    geometry_msgs::TransformStamped transform;
    transform.header = odom.header;
    transform.child_frame_id = base_frame_;
    transform.transform.translation.x = s.x;
    transform.transform.translation.y = s.y;
    transform.transform.translation.z = s.body_height;
    transform.transform.rotation = orientation;
    tf_broadcaster_.sendTransform(transform);

    if (ticks_++ % marker_every_ == 0) publishMarker(odom.header, odom.pose.pose, s);
  }

  void publishMarker(const std_msgs::Header& header, const geometry_msgs::Pose& pose, const urgr::Go1SimState& s) {
    visualization_msgs::Marker marker;
    marker.header = header;
    marker.ns = "go1_sim";
    marker.id = 0;
    marker.type = visualization_msgs::Marker::CUBE;
    marker.action = visualization_msgs::Marker::ADD;
    marker.pose = pose;
    marker.pose.position.z = s.body_height / 2.0;  // the box reaches from the ground to the body
    marker.scale.x = 0.645;                        // Go1 body length, width (m)
    marker.scale.y = 0.28;
    marker.scale.z = std::max(0.05, s.body_height);
    marker.color.a = 0.9f;
    // Colour says what the robot does: green walking, blue standing, orange changing posture, grey lying.
    switch (s.posture) {
      case urgr::Go1SimPosture::Lying:
        marker.color.r = marker.color.g = marker.color.b = 0.5f;
        break;
      case urgr::Go1SimPosture::StandingDown:
      case urgr::Go1SimPosture::StandingUp:
        marker.color.r = 1.0f;
        marker.color.g = 0.6f;
        break;
      case urgr::Go1SimPosture::Standing:
        if (s.mode == urgr::Go1Mode::Walk) {
          marker.color.g = 0.8f;
        } else {
          marker.color.b = 0.9f;
          marker.color.g = 0.4f;
        }
        break;
    }
    marker_pub_.publish(marker);
  }

  urgr::Go1Sim sim_;
  std::string odom_frame_, base_frame_;
  int marker_every_ = 10;
  unsigned long ticks_ = 0;
  bool was_timed_out_ = true;
  double last_high_cmd_ = -1e9;
  ros::Subscriber high_cmd_sub_, cmd_vel_sub_;
  ros::Publisher high_state_pub_, odom_pub_, marker_pub_;
  ros::Timer timer_;
  tf2_ros::TransformBroadcaster tf_broadcaster_;
};

}  // namespace

int main(int argc, char** argv) {
  ros::init(argc, argv, "go1_sim");
  ros::NodeHandle nh;
  ros::NodeHandle pnh("~");
  try {
    Go1SimNode node(nh, pnh);
    ros::spin();
  } catch (const urgr::Error& e) {
    ROS_FATAL("go1_sim: refusing to start: %s", e.what());
    return 1;
  }
  return 0;
}
