// Publishes a camera, video file or image folder on camera/image_raw. See docs/PARAMETERS.md.
#include <ros/ros.h>

#include "urgr_ros/camera_ros.hpp"
#include "urgr_ros/ros_params.hpp"

int main(int argc, char** argv) {
  ros::init(argc, argv, "camera_node");
  ros::NodeHandle nh, pnh("~");
  try {
    urgr_ros::CameraRos camera(nh, pnh);
    const bool exit_at_end = urgr_ros::param(pnh, "exit_at_end", true);
    if (exit_at_end) camera.setOnEnd([] { ros::shutdown(); });
    ros::spin();
  } catch (const std::exception& e) {
    ROS_FATAL("camera_node: %s", e.what());
    return 1;
  }
  return 0;
}
