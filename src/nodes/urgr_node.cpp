// Recognizes the user's gesture in every camera frame. See docs/PARAMETERS.md.
#include <ros/ros.h>

#include "urgr_ros/recognizer_ros.hpp"

int main(int argc, char** argv) {
  ros::init(argc, argv, "urgr_node");
  ros::NodeHandle nh, pnh("~");
  try {
    urgr_ros::RecognizerRos recognizer(nh, pnh);
    ros::spin();
  } catch (const std::exception& e) {
    ROS_FATAL("urgr_node: %s", e.what());
    return 1;
  }
  return 0;
}
