// urgr_node / urgr/RecognizerNodelet: runs the core Recognizer on camera/image_raw and publishes
// urgr/gesture (+ urgr/image_annotated while subscribed, the user's position as PointStamped and tf,
// the user's body keypoints as urgr/Skeleton2D on urgr/skeleton when a pose net runs, and the gesturing
// hand's landmarks as urgr/HandLandmarks2D on urgr/hand_landmarks when a hand-landmark net runs).
// See docs/PARAMETERS.md.
#pragma once

#include <cstdint>
#include <map>
#include <memory>
#include <mutex>

#include <cv_bridge/cv_bridge.h>
#include <image_transport/image_transport.h>
#include <ros/ros.h>
#include <sensor_msgs/CameraInfo.h>
#include <tf2_ros/transform_broadcaster.h>

#include "urgr/perception/pipelined_recognizer.hpp"
#include "urgr/perception/recognizer.hpp"

namespace urgr_ros {

/// The recognizer configuration from private parameters (model paths, thresholds). Throws
/// urgr::Error naming a parameter of the wrong type or out of range.
urgr::RecognizerConfig readRecognizerConfig(const ros::NodeHandle& pnh);

class RecognizerRos {
 public:
  /// Loads the models; throws urgr::Error naming the file or parameter at fault.
  RecognizerRos(ros::NodeHandle nh, ros::NodeHandle pnh);

 private:
  void onImage(const sensor_msgs::ImageConstPtr& image);
  /// False for a frame that must not be processed: stamped at or before the newest processed frame
  /// (seen already: a looped bag, a camera clock reset) or ahead of ROS time. Logs once per jump.
  bool acceptStamp(const ros::Time& stamp);
  void onCameraInfo(const sensor_msgs::CameraInfoConstPtr& info);
  /// A frame between conversion and its published result.
  struct Frame {
    sensor_msgs::ImageConstPtr image;
    cv_bridge::CvImageConstPtr bgr;
    double convert_ms = 0;
  };
  void publish(const Frame& frame, const urgr::Recognition& result);
  void onPipelinedResult(urgr::PipelinedResult&& result);  // on the pipeline's worker thread
  urgr::Recognizer& recognizer() { return pipeline_ ? *pipeline_->recognizer() : *recognizer_; }

  ros::NodeHandle nh_, pnh_;
  std::unique_ptr<urgr::Recognizer> recognizer_;
  image_transport::ImageTransport transport_;
  image_transport::Subscriber image_sub_;
  image_transport::Publisher annotated_pub_;
  ros::Subscriber info_sub_;
  ros::Publisher gesture_pub_, position_pub_, skeleton_pub_, hand_landmarks_pub_;
  tf2_ros::TransformBroadcaster tf_broadcaster_;
  std::string user_frame_;

  std::mutex camera_mutex_;
  urgr::CameraIntrinsics camera_;
  ros::Time newest_stamp_;     // of the newest processed frame
  ros::Time last_ros_time_;    // ROS time at the last frame: going back means a new timeline
  double max_future_stamp_ = 0.1;
  bool behind_ = false;        // frames are being refused as already seen; logged when it starts
  int refused_behind_ = 0;
  double fps_ = 0;
  ros::WallTime last_frame_wall_;

  std::mutex in_flight_mutex_;
  std::map<std::uint64_t, Frame> in_flight_;  // submitted to pipeline_, by tag
  std::uint64_t next_tag_ = 0;
  // Last: destroyed first, it delivers the frames in flight through the members above.
  std::unique_ptr<urgr::PipelinedRecognizer> pipeline_;  // ~pipelined (null: recognizer_ in the callback)
};

}  // namespace urgr_ros
