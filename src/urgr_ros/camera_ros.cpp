#include "urgr_ros/camera_ros.hpp"

#include <cmath>

#include <cv_bridge/cv_bridge.h>
#include <opencv2/imgproc.hpp>
#include <sensor_msgs/image_encodings.h>

#include "urgr_ros/camera_info_conversion.hpp"
#include "urgr_ros/ros_params.hpp"
#include "urgr/perception/camera_model.hpp"
#include "urgr/common/error.hpp"

namespace urgr_ros {

CameraRos::CameraRos(ros::NodeHandle nh, ros::NodeHandle pnh)
    : nh_(nh), pnh_(pnh), transport_(nh) {
  source_spec_ = param(pnh_, "source", "0");
  urgr::FrameSourceOptions options;
  options.loop = param(pnh_, "loop", false);
  width_ = param(pnh_, "width", 0);
  height_ = param(pnh_, "height", 0);
  requireInRange(pnh_, "width", width_, 0, 8192);
  requireInRange(pnh_, "height", height_, 0, 8192);
  if ((width_ == 0) != (height_ == 0)) throw urgr::Error("parameters ~width and ~height must be set together");
  options.width = width_;
  options.height = height_;
  double rate = param(pnh_, "rate", 30.0);
  requireInRange(pnh_, "rate", rate, 0.0, 1000.0);
  options.device_fps = rate;
  frame_id_ = param(pnh_, "frame_id", "camera_optical_frame");
  hfov_rad_ = param(pnh_, "hfov_deg", 65.0) * M_PI / 180.0;
  requireInRange(pnh_, "hfov_deg", hfov_rad_ * 180.0 / M_PI, 1.0, 179.0);
  retry_period_s_ = param(pnh_, "retry_period", 1.0);
  wait_for_subscribers_ = param(pnh_, "wait_for_subscribers", 0);
  requireInRange(pnh_, "wait_for_subscribers", wait_for_subscribers_, 0, 100);
  requireInRange(pnh_, "retry_period", retry_period_s_, 0.01, 60.0);

  source_ = urgr::FrameSource::open(source_spec_, options);

  const std::string camera_name = param(pnh_, "camera_name", "camera");
  const std::string info_url = param(pnh_, "camera_info_url", "");
  info_manager_ = std::make_unique<camera_info_manager::CameraInfoManager>(nh_, camera_name, info_url);
  if (!info_url.empty() && !info_manager_->isCalibrated()) {
    ROS_WARN("camera_info_url %s gave no calibration; publishing a %.0f deg field-of-view pinhole model instead",
             info_url.c_str(), hfov_rad_ * 180.0 / M_PI);
  }

  publisher_ = transport_.advertiseCamera("camera/image_raw", 1);
  // Rate 0 means "as fast as the source": a file's own rate, or 30 Hz for a folder.
  if (rate == 0) rate = source_->nativeFps() > 0 ? source_->nativeFps() : 30.0;
  ROS_INFO("camera: publishing %s at %.1f Hz on %s (frame %s)", source_->describe().c_str(), rate,
           nh_.resolveName("camera/image_raw").c_str(), frame_id_.c_str());
  timer_ = nh_.createWallTimer(ros::WallDuration(1.0 / rate), &CameraRos::tick, this);
}

sensor_msgs::CameraInfo CameraRos::cameraInfoFor(int width, int height) {
  sensor_msgs::CameraInfo info;
  if (info_manager_->isCalibrated()) {
    info = info_manager_->getCameraInfo();
    if (static_cast<int>(info.width) == width && static_cast<int>(info.height) == height) return info;
    ROS_WARN_THROTTLE(10, "camera calibration is for %ux%u but frames are %dx%d; using the field-of-view model",
                      info.width, info.height, width, height);
  }
  return cameraInfoFromIntrinsics(urgr::CameraIntrinsics::fromFieldOfView(width, height, hfov_rad_));
}

void CameraRos::tick(const ros::WallTimerEvent&) {
  if (ended_) return;
  // Offline runs and tests want every frame: hold the first one until the consumers are connected.
  // CameraPublisher counts the larger of its image and info subscriptions, so once enough are seen,
  // give the other topic's connections half a second to settle.
  if (published_ == 0 && wait_for_subscribers_ > 0) {
    if (static_cast<int>(publisher_.getNumSubscribers()) < wait_for_subscribers_) return;
    if (subscribers_seen_.isZero()) subscribers_seen_ = ros::WallTime::now();
    if (ros::WallTime::now() - subscribers_seen_ < ros::WallDuration(0.5)) return;
  }
  cv::Mat frame;
  // A folder may hold a few undecodable files: skip them within this tick rather than stall.
  for (int attempt = 0; attempt < 16; ++attempt) {
    const urgr::FrameStatus status = source_->read(frame);
    if (status == urgr::FrameStatus::Ok) break;
    if (status == urgr::FrameStatus::Skipped) {
      ROS_WARN("camera: %s (skipped)", source_->error().c_str());
      continue;
    }
    if (status == urgr::FrameStatus::Ended) {
      ended_ = true;
      ROS_INFO("camera: end of %s after %zu frames", source_->describe().c_str(), published_);
      if (on_end_) on_end_();
      return;
    }
    // A live camera stopped: publish nothing (downstream must see the silence) and retry.
    ROS_WARN_THROTTLE(5, "camera: %s; retrying every %.1f s", source_->error().c_str(), retry_period_s_);
    const ros::WallTime now = ros::WallTime::now();
    if (now >= next_retry_) {
      next_retry_ = now + ros::WallDuration(retry_period_s_);
      if (source_->reopen()) ROS_INFO("camera: %s reopened", source_->describe().c_str());
    }
    return;
  }
  if (frame.empty()) return;
  if (width_ > 0 && (frame.cols != width_ || frame.rows != height_)) {
    cv::resize(frame, frame, cv::Size(width_, height_), 0, 0, cv::INTER_AREA);
  }
  std_msgs::Header header;
  header.stamp = ros::Time::now();  // capture time: the frame was read just now
  header.frame_id = frame_id_;
  header.seq = static_cast<uint32_t>(published_);
  auto image = cv_bridge::CvImage(header, sensor_msgs::image_encodings::BGR8, frame).toImageMsg();
  auto info = boost::make_shared<sensor_msgs::CameraInfo>(cameraInfoFor(frame.cols, frame.rows));
  info->header = header;
  publisher_.publish(image, info);
  ++published_;
}

}  // namespace urgr_ros
