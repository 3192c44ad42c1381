// camera_node / urgr/CameraNodelet: publishes frames of a FrameSource on camera/image_raw +
// camera/camera_info through an image_transport CameraPublisher. See docs/PARAMETERS.md.
#pragma once

#include <memory>
#include <string>

#include <camera_info_manager/camera_info_manager.h>
#include <image_transport/image_transport.h>
#include <ros/ros.h>

#include "urgr/perception/frame_source.hpp"

namespace urgr_ros {

class CameraRos {
 public:
  /// Opens the source named by ~source. Throws urgr::Error when it cannot be opened or a parameter
  /// is invalid.
  CameraRos(ros::NodeHandle nh, ros::NodeHandle pnh);

  /// Called when a file source ends without looping (camera_node shuts down: the clip is over).
  void setOnEnd(std::function<void()> on_end) { on_end_ = std::move(on_end); }

 private:
  void tick(const ros::WallTimerEvent&);
  sensor_msgs::CameraInfo cameraInfoFor(int width, int height);

  ros::NodeHandle nh_, pnh_;
  std::unique_ptr<urgr::FrameSource> source_;
  std::unique_ptr<camera_info_manager::CameraInfoManager> info_manager_;
  image_transport::ImageTransport transport_;
  image_transport::CameraPublisher publisher_;
  ros::WallTimer timer_;
  std::function<void()> on_end_;
  std::string frame_id_;
  std::string source_spec_;
  int width_ = 0, height_ = 0;
  double hfov_rad_ = 0;
  double retry_period_s_ = 1.0;
  int wait_for_subscribers_ = 0;
  ros::WallTime next_retry_;
  ros::WallTime subscribers_seen_;
  std::size_t published_ = 0;
  bool ended_ = false;
};

}  // namespace urgr_ros
