#include "urgr_ros/recognizer_ros.hpp"

#include <cmath>
#include <limits>

#include <cv_bridge/cv_bridge.h>
#include <geometry_msgs/PointStamped.h>
#include <geometry_msgs/TransformStamped.h>
#include <opencv2/core/utility.hpp>
#include <ros/package.h>
#include <sensor_msgs/image_encodings.h>

#include "urgr_ros/camera_info_conversion.hpp"
#include "urgr_ros/ros_params.hpp"
#include "urgr/GestureStamped.h"
#include "urgr/HandLandmarks2D.h"
#include "urgr/Skeleton2D.h"
#include "urgr/perception/annotate.hpp"
#include "urgr/common/error.hpp"
#include "urgr/common/heap_tuning.hpp"
#include "urgr/perception/model_manifest.hpp"
#include "urgr/perception/pose_reading.hpp"

namespace urgr_ros {
namespace enc = sensor_msgs::image_encodings;

urgr::RecognizerConfig readRecognizerConfig(const ros::NodeHandle& pnh) {
  urgr::RecognizerConfig config;
  // The stages come from ~models_dir's manifest (models/recognizer.json: what ships). A model parameter
  // that is set replaces the manifest's file: a path must load, "" or "none" switches the stage off
  // ("none" because roslaunch drops an empty `arg:=` given on its command line).
  urgr::ModelOverrides overrides;
  const auto given = [&](const char* name, std::optional<std::string>& out) {
    if (pnh.hasParam(name)) out = param(pnh, name, "");
  };
  given("detector_model", overrides.detector_model);
  given("hqnet_model", overrides.hqnet_model);
  given("classifier_model", overrides.classifier_model);
  given("hand_locator_model", overrides.hand_locator_model);
  given("hand_classifier_model", overrides.hand_classifier_model);
  given("pose_model", overrides.pose_model);
  given("hand_landmarks_model", overrides.hand_landmarks_model);
  if (pnh.hasParam("hand_quick_read")) overrides.hand_quick_read = param(pnh, "hand_quick_read", true);
  const std::string models_dir = param(pnh, "models_dir", ros::package::getPath("urgr") + "/models");
  const urgr::ModelSelection models = urgr::selectModels(models_dir, overrides);
  models.applyTo(config);
  // Which file each stage runs, and why one is off, follows in describeStages(): one line per stage.
  ROS_INFO("urgr: models from %s; a set *_model parameter replaces one", models.origin.c_str());
  config.hand_from_pose = param(pnh, "hand_from_pose", config.hand_from_pose);
  config.hand_pose_prior_gain = param(pnh, "hand_pose_prior_gain", config.hand_pose_prior_gain);
  config.hand_pose_prior_sigma = param(pnh, "hand_pose_prior_sigma", config.hand_pose_prior_sigma);
  config.hand_pose_prior_idle_weight = param(pnh, "hand_pose_prior_idle_weight", config.hand_pose_prior_idle_weight);
  config.hand_landmarks_min_forearm_px =
      param(pnh, "hand_landmarks_min_forearm_px", config.hand_landmarks_min_forearm_px);
  config.hand_landmarks_side_over_forearm =
      param(pnh, "hand_landmarks_side_over_forearm", config.hand_landmarks_side_over_forearm);
  config.hand_mirror_read = urgr::mirrorReadFromName(param(pnh, "hand_mirror_read", std::string(urgr::mirrorReadName(config.hand_mirror_read))));
  // Every default is the core's (one place); config/recognizer.yaml holds the shipped values.
  config.detector.score_threshold = static_cast<float>(param(pnh, "score_threshold", double(config.detector.score_threshold)));
  config.detector.nms_threshold = static_cast<float>(param(pnh, "nms_threshold", double(config.detector.nms_threshold)));
  config.detector.threads = param(pnh, "threads", config.detector.threads);
  config.detector.input_size = param(pnh, "detector_input_size", config.detector.input_size);
  auto& finder = config.finder;
  finder.small_person_search = param(pnh, "small_person_search", finder.small_person_search);
  finder.full_frame_every = param(pnh, "full_frame_every", finder.full_frame_every);
  finder.tile_rows = param(pnh, "tile_rows", finder.tile_rows);
  finder.tile_cols = param(pnh, "tile_cols", finder.tile_cols);
  finder.tile_overlap = param(pnh, "tile_overlap", finder.tile_overlap);
  finder.tiles_per_frame = param(pnh, "tiles_per_frame", finder.tiles_per_frame);
  finder.tiles_per_frame_tracked = param(pnh, "tiles_per_frame_tracked", finder.tiles_per_frame_tracked);
  finder.window_scale = param(pnh, "window_scale", finder.window_scale);
  finder.min_window_height = param(pnh, "min_window_height", finder.min_window_height);
  finder.window_score_threshold = static_cast<float>(param(pnh, "window_score_threshold", double(finder.window_score_threshold)));
  finder.merge_iou = param(pnh, "merge_iou", finder.merge_iou);
  finder.match_iou = param(pnh, "match_iou", finder.match_iou);
  finder.match_centre = param(pnh, "match_centre", finder.match_centre);
  finder.max_missed = param(pnh, "max_missed", finder.max_missed);
  finder.policy = urgr::userPolicyFromName(param(pnh, "user_policy", urgr::userPolicyName(finder.policy)));
  finder.gesture_candidates = param(pnh, "gesture_candidates", finder.gesture_candidates);
  finder.gesture_handover = param(pnh, "gesture_handover", finder.gesture_handover);
  finder.user_start_score = static_cast<float>(param(pnh, "user_start_score", double(finder.user_start_score)));
  finder.user_min_height_ratio = param(pnh, "user_min_height_ratio", finder.user_min_height_ratio);
  auto& search = config.search;
  search.detect_every = param(pnh, "detect_every", search.detect_every);
  search.predict_motion = param(pnh, "predict_motion", search.predict_motion);
  search.follow_pose = param(pnh, "follow_pose", search.follow_pose);
  search.asynchronous = param(pnh, "async_search", search.asynchronous);
  search.max_age_s = param(pnh, "max_search_age", search.max_age_s);
  search.scene_cut_threshold = param(pnh, "scene_cut_threshold", search.scene_cut_threshold);
  search.search_nice = param(pnh, "async_search_nice", search.search_nice);
  config.hqnet_max_diagonal_px = param(pnh, "hqnet_max_diagonal_px", config.hqnet_max_diagonal_px);
  config.crop_ratio = param(pnh, "crop_ratio", config.crop_ratio);
  config.person_height_m = param(pnh, "person_height_m", config.person_height_m);
  config.max_image_width = param(pnh, "max_image_width", config.max_image_width);
  config.max_image_height = param(pnh, "max_image_height", config.max_image_height);
  try {
    config.validate();
  } catch (const urgr::Error& e) {
    throw urgr::Error(std::string(e.what()) + " (node " + pnh.getNamespace() + ")");
  }
  return config;
}

RecognizerRos::RecognizerRos(ros::NodeHandle nh, ros::NodeHandle pnh)
    : nh_(nh), pnh_(pnh), transport_(nh) {
  const urgr::RecognizerConfig config = readRecognizerConfig(pnh_);
  if (!urgr::keepFreedMemoryInHeap()) ROS_WARN("urgr: mallopt refused: freed memory goes back to the kernel (slower)");
  // Pipelined: the person search of a frame runs in this callback while HQ-Net + GViT of the previous
  // frame run on a second thread, so both cores work; results are published in frame order.
  const bool pipelined = param(pnh_, "pipelined", true);
  if (config.search.asynchronous && !pipelined) {
    throw urgr::Error("~async_search needs ~pipelined: true (the nets run on the pipeline's worker) (node " +
                      pnh_.getNamespace() + ")");
  }
  if (pipelined) {
    if (config.detector.threads > 0) cv::setNumThreads(config.detector.threads);  // both stages share it
    pipeline_ = std::make_unique<urgr::PipelinedRecognizer>(
        config, [this](urgr::PipelinedResult&& result) { onPipelinedResult(std::move(result)); });
  } else {
    recognizer_ = std::make_unique<urgr::Recognizer>(config);
  }
  for (const auto& line : recognizer().describeStages()) ROS_INFO("urgr: %s", line.c_str());
  ROS_INFO("urgr: %s", config.search.asynchronous
                           ? "pipelined, asynchronous person search: search on its own thread | crop in the callback | "
                             "HQ-Net + the gesture classifier on a second thread"
                       : pipeline_ ? "pipelined: person search | HQ-Net + the gesture classifier on a second thread"
                                   : "sequential");
  user_frame_ = param(pnh_, "user_frame", "urgr_user");
  max_future_stamp_ = param(pnh_, "max_future_stamp_s", max_future_stamp_);
  if (pnh_.hasParam("max_future_stamp")) {  // the old name, read for one release (docs/PARAMETERS.md)
    max_future_stamp_ = param(pnh_, "max_future_stamp", max_future_stamp_);
    ROS_WARN("urgr: ~max_future_stamp is deprecated: use ~max_future_stamp_s (the behaviour's name too)");
  }
  if (!(max_future_stamp_ >= 0.0 && max_future_stamp_ <= 3600.0)) {
    throw urgr::Error("~max_future_stamp_s = " + std::to_string(max_future_stamp_) + " must be in [0, 3600] s (node " +
                      pnh_.getNamespace() + ")");
  }

  gesture_pub_ = nh_.advertise<urgr::GestureStamped>("urgr/gesture", 10);
  position_pub_ = nh_.advertise<geometry_msgs::PointStamped>("urgr/user_position", 10);
  // One per frame while a pose net runs, with the frame's stamp (empty skeleton: no user this frame).
  if (!recognizer().config().pose_model.empty()) skeleton_pub_ = nh_.advertise<urgr::Skeleton2D>("urgr/skeleton", 10);
  // Likewise one per frame while a hand-landmark net runs (empty: no hand read this frame).
  if (!recognizer().config().hand_landmarks_model.empty()) {
    hand_landmarks_pub_ = nh_.advertise<urgr::HandLandmarks2D>("urgr/hand_landmarks", 10);
  }
  annotated_pub_ = transport_.advertise("urgr/image_annotated", 1);
  info_sub_ = nh_.subscribe("camera/camera_info", 1, &RecognizerRos::onCameraInfo, this);
  // Queue of one: a frame that arrives while the last one is processed replaces any older waiting
  // frame, so the recognizer never falls behind the camera.
  const image_transport::TransportHints hints(param(pnh_, "image_transport", "raw"), ros::TransportHints(), pnh_);
  image_sub_ = transport_.subscribe("camera/image_raw", 1, &RecognizerRos::onImage, this, hints);
}

void RecognizerRos::onCameraInfo(const sensor_msgs::CameraInfoConstPtr& info) {
  const urgr::CameraIntrinsics camera = intrinsicsFromCameraInfo(*info);
  std::lock_guard<std::mutex> lock(camera_mutex_);
  camera_ = camera;
}

bool RecognizerRos::acceptStamp(const ros::Time& stamp) {
  const ros::Time ros_now = ros::Time::now();
  if (ros_now < last_ros_time_) {
    // Sim time went back (rosbag play --clock --loop, a restarted simulator): every node's "now" is
    // on a new timeline, so its frames are new, even with stamps seen before. The behaviour node
    // stops the robot at the same jump and waits for a new stable gesture.
    ROS_WARN("urgr: ROS time jumped back by %.3f s (bag loop with --clock or a restarted clock): tracking reset, "
             "frames are processed again from stamp %.3f", (last_ros_time_ - ros_now).toSec(), stamp.toSec());
    newest_stamp_ = ros::Time();
    behind_ = false;
    refused_behind_ = 0;
    // The frames of the old timeline leave before tracking (and the asynchronous search) resets.
    if (pipeline_) pipeline_->reset(); else recognizer_->reset();
  }
  last_ros_time_ = ros_now;

  if ((stamp - ros_now).toSec() > max_future_stamp_) {
    // Processed, it would become the newest stamp and hold back every live frame until then.
    ROS_WARN_THROTTLE(5, "urgr: frame stamped %.3f s ahead of ROS time (%.3f) not processed (~max_future_stamp_s %.2f s)%s",
                      (stamp - ros_now).toSec(), ros_now.toSec(), max_future_stamp_,
                      ros_now.isZero() ? ": ROS time is 0, use_sim_time without a /clock?" : "");
    return false;
  }
  if (!newest_stamp_.isZero() && stamp <= newest_stamp_) {
    if (!behind_) {
      // Once per run of refused frames (and at most every 5 s: a camera that repeats every stamp).
      ROS_WARN_THROTTLE(5, "urgr: frame stamped %.3f is %.3f s behind the newest processed frame (%.3f)%s: not processed; frames "
               "are skipped until their stamps pass it or ROS time jumps back",
               stamp.toSec(), (newest_stamp_ - stamp).toSec(), newest_stamp_.toSec(),
               stamp == newest_stamp_ ? ", the same stamp (already processed)" : " (bag loop or camera clock reset)");
      behind_ = true;
    }
    ++refused_behind_;
    return false;
  }
  if (behind_) {
    ROS_INFO_THROTTLE(5, "urgr: stamps passed the newest processed frame again after %d skipped frames", refused_behind_);
    behind_ = false;
    refused_behind_ = 0;
  }
  return true;
}

void RecognizerRos::onImage(const sensor_msgs::ImageConstPtr& image) {
  if (!acceptStamp(image->header.stamp)) return;

  const auto convert_start = ros::WallTime::now();
  cv_bridge::CvImageConstPtr frame;
  try {
    // Colour and grey 8-bit images are converted; anything else (depth, 16-bit, Bayer...) is refused.
    if (image->width == 0 || image->height == 0) throw urgr::Error("empty image");
    // Before any copy or conversion: an oversized frame must cost nothing but its message.
    const std::string size_problem = recognizer().config().checkFrameSize(
        static_cast<int>(std::min<std::uint32_t>(image->width, 1u << 30)),
        static_cast<int>(std::min<std::uint32_t>(image->height, 1u << 30)));
    if (!size_problem.empty()) throw urgr::Error(size_problem + " (~max_image_width, ~max_image_height)");
    if (!enc::isColor(image->encoding) && !enc::isMono(image->encoding)) {
      throw urgr::Error("encoding " + image->encoding + " is not a colour or grey image");
    }
    if (enc::bitDepth(image->encoding) != 8) {
      throw urgr::Error("encoding " + image->encoding + " is not 8-bit");
    }
    frame = cv_bridge::toCvShare(image, enc::BGR8);
  } catch (const std::exception& e) {
    ROS_WARN_THROTTLE(5, "urgr: frame %ux%u '%s' from %s skipped: %s", image->width, image->height,
                      image->encoding.c_str(), image->header.frame_id.c_str(), e.what());
    return;
  }
  const double convert_ms = (ros::WallTime::now() - convert_start).toSec() * 1000.0;

  urgr::CameraIntrinsics camera;
  {
    std::lock_guard<std::mutex> lock(camera_mutex_);
    camera = camera_;
  }
  if (pipeline_) {
    const std::uint64_t tag = next_tag_++;
    {
      std::lock_guard<std::mutex> lock(in_flight_mutex_);
      in_flight_[tag] = {image, frame, convert_ms};
    }
    try {
      pipeline_->submit(frame->image, &camera, tag);
    } catch (const std::exception& e) {  // publishing an earlier result failed; this frame was not taken
      std::lock_guard<std::mutex> lock(in_flight_mutex_);
      in_flight_.erase(tag);
      ROS_ERROR_THROTTLE(5, "urgr: %s", e.what());
      return;
    }
    newest_stamp_ = image->header.stamp;
    return;
  }
  urgr::Recognition result;
  try {
    result = recognizer_->recognize(frame->image, &camera);
  } catch (const std::exception& e) {
    ROS_WARN_THROTTLE(5, "urgr: frame %ux%u skipped: %s", image->width, image->height, e.what());
    return;
  }
  newest_stamp_ = image->header.stamp;
  publish({image, frame, convert_ms}, result);
}

void RecognizerRos::onPipelinedResult(urgr::PipelinedResult&& result) {
  Frame frame;
  {
    std::lock_guard<std::mutex> lock(in_flight_mutex_);
    const auto found = in_flight_.find(result.tag);
    if (found == in_flight_.end()) return;
    frame = std::move(found->second);
    in_flight_.erase(found);
  }
  if (!result.ok()) {
    ROS_WARN_THROTTLE(5, "urgr: frame %ux%u skipped: %s", frame.image->width, frame.image->height, result.error.c_str());
    return;
  }
  const double max_age_ms = 1000.0 * recognizer().config().search.max_age_s;
  if (result.recognition.search_stale && result.recognition.search_age_ms > max_age_ms) {
    ROS_WARN_THROTTLE(5, "urgr: the newest person search is %.0f ms old (~max_search_age %.0f ms): frames have no user "
                      "until a newer one ends (CPU overloaded?)", result.recognition.search_age_ms, max_age_ms);
  }
  publish(frame, result.recognition);
}

void RecognizerRos::publish(const Frame& frame, const urgr::Recognition& result) {
  const sensor_msgs::ImageConstPtr& image = frame.image;
  const double convert_ms = frame.convert_ms;
  const ros::WallTime now = ros::WallTime::now();
  if (!last_frame_wall_.isZero()) {
    const double instant = 1.0 / std::max(1e-6, (now - last_frame_wall_).toSec());
    fps_ = fps_ == 0 ? instant : 0.9 * fps_ + 0.1 * instant;
  }
  last_frame_wall_ = now;

  urgr::GestureStamped msg;
  msg.header = image->header;
  msg.persons = static_cast<uint16_t>(std::min<std::size_t>(result.persons.size(), 65535));
  msg.gesture = static_cast<uint8_t>(urgr::gestureId(result.scores.gesture));
  msg.gesture_name = std::string(urgr::gestureName(result.scores.gesture));
  msg.confidence = result.classified ? result.scores.confidence : 0.0f;
  if (result.classified) msg.probabilities.assign(result.scores.probabilities.begin(), result.scores.probabilities.end());
  msg.user_found = result.user_found();
  msg.user_id = result.seenUserId();
  const float nan = std::numeric_limits<float>::quiet_NaN();
  msg.distance = nan;
  msg.bearing = nan;
  if (result.user_found()) {
    const auto& user = result.persons[static_cast<std::size_t>(result.user)];
    const cv::Rect box = cv::Rect(user.box) & cv::Rect(0, 0, frame.bgr->image.cols, frame.bgr->image.rows);
    msg.user_roi.x_offset = static_cast<uint32_t>(box.x);
    msg.user_roi.y_offset = static_cast<uint32_t>(box.y);
    msg.user_roi.width = static_cast<uint32_t>(box.width);
    msg.user_roi.height = static_cast<uint32_t>(box.height);
    msg.detection_score = user.score;
    if (std::isfinite(result.position.range_m)) {
      msg.distance = static_cast<float>(result.position.range_m);
      msg.distance_is_upper_bound = result.position.range_is_upper_bound;
      msg.bearing = static_cast<float>(result.position.bearing_rad);
    }
  }
  msg.arm = result.arm;
  msg.enhanced = result.enhanced;
  if (result.hand_located) {
    const cv::Rect hand = result.hand_region & cv::Rect(0, 0, frame.bgr->image.cols, frame.bgr->image.rows);
    if (!hand.empty()) {  // a square wholly past the frame's edge (edge pixels only) is not a place to show
      msg.hand_located = true;
      msg.hand_roi.x_offset = static_cast<uint32_t>(hand.x);
      msg.hand_roi.y_offset = static_cast<uint32_t>(hand.y);
      msg.hand_roi.width = static_cast<uint32_t>(hand.width);
      msg.hand_roi.height = static_cast<uint32_t>(hand.height);
      msg.hand_confidence = result.hand_confidence;
    }
  }
  msg.timings.convert_ms = static_cast<float>(convert_ms);
  msg.timings.detect_ms = static_cast<float>(result.ms.detect);
  msg.timings.crop_ms = static_cast<float>(result.ms.crop);
  msg.timings.enhance_ms = static_cast<float>(result.ms.enhance);
  // The message has one field for gesture classification: with the hand stage, locator + hand classifier.
  msg.timings.classify_ms = static_cast<float>(result.ms.locate_hand + result.ms.classify);
  msg.timings.pose_ms = static_cast<float>(result.ms.pose);
  msg.timings.total_ms = static_cast<float>(result.ms.total + convert_ms);
  gesture_pub_.publish(msg);
  if (skeleton_pub_) {
    urgr::Skeleton2D skeleton;
    skeleton.header = image->header;
    if (!result.pose.empty()) {
      const float width = static_cast<float>(frame.bgr->image.cols), height = static_cast<float>(frame.bgr->image.rows);
      for (const urgr::Keypoint& k : urgr::skeleton18(result.pose)) {
        urgr::NormalizedPointOfInterest2D point;
        point.x = k.point.x / width;
        point.y = k.point.y / height;
        point.c = k.score;
        skeleton.skeleton.push_back(point);
      }
    }
    skeleton_pub_.publish(skeleton);
  }
  if (hand_landmarks_pub_) {
    urgr::HandLandmarks2D hand;
    hand.header = image->header;
    if (!result.hand_landmarks.empty()) {
      const float width = static_cast<float>(frame.bgr->image.cols), height = static_cast<float>(frame.bgr->image.rows);
      hand.side = result.arm;
      hand.presence = result.hand_landmarks.presence;
      for (const urgr::Keypoint& k : result.hand_landmarks.points) {
        urgr::NormalizedPointOfInterest2D point;
        point.x = k.point.x / width;
        point.y = k.point.y / height;
        point.c = k.score;
        hand.landmarks.push_back(point);
      }
    }
    hand_landmarks_pub_.publish(hand);
  }

  if (result.user_found() && std::isfinite(result.position.range_m)) {
    geometry_msgs::PointStamped point;
    point.header = image->header;
    point.point.x = result.position.optical.x;
    point.point.y = result.position.optical.y;
    point.point.z = result.position.optical.z;
    position_pub_.publish(point);
    geometry_msgs::TransformStamped transform;
    transform.header = image->header;
    transform.child_frame_id = user_frame_;
    transform.transform.translation.x = point.point.x;
    transform.transform.translation.y = point.point.y;
    transform.transform.translation.z = point.point.z;
    transform.transform.rotation.w = 1.0;
    tf_broadcaster_.sendTransform(transform);
  }

  // Drawing costs a copy and a few ms: only while somebody watches.
  if (annotated_pub_.getNumSubscribers() > 0) {
    cv_bridge::CvImage annotated(image->header, enc::BGR8, frame.bgr->image.clone());
    urgr::drawRecognition(annotated.image, result, fps_);
    annotated_pub_.publish(annotated.toImageMsg());
  }
}

}  // namespace urgr_ros
