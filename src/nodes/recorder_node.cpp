// recorder_node: collects a real ultra-range dataset the way the paper did (section 3.2): the operator
// stands the user at a measured distance, sets the gesture and distance, and records; frames are
// saved in the dataset format (images + labels.jsonl) with the person box the running recognizer
// found in that very frame (urgr/gesture, matched by stamp), and with the hand stage running where it
// put the hand (`hand_proposal`, for training/label_hands.py). Counts per class and per metre (0-25 m)
// are shown so the spread can be kept uniform. A killed recorder leaves every finished sample
// readable (urgr::DatasetWriter). See docs/PARAMETERS.md.
//
// Keyboard (when started from a terminal):  <gesture> <metres> [left|right]  set the label
//   r  start/stop recording      b [N]  record N frames then stop      c  counts      h  help      q  quit
// Service: ~record (std_srvs/SetBool) starts (with ~gesture, ~distance_m, ~arm read then) or stops.
#include <unistd.h>

#include <cmath>
#include <deque>
#include <iomanip>
#include <iostream>
#include <map>
#include <mutex>
#include <sstream>
#include <thread>

#include <cv_bridge/cv_bridge.h>
#include <ros/ros.h>
#include <sensor_msgs/CameraInfo.h>
#include <sensor_msgs/Image.h>
#include <sensor_msgs/image_encodings.h>
#include <std_srvs/SetBool.h>

#include "urgr_ros/camera_info_conversion.hpp"
#include "urgr_ros/ros_params.hpp"
#include "urgr/GestureStamped.h"
#include "urgr/data/dataset.hpp"
#include "urgr/common/error.hpp"

namespace {

constexpr int kMetres = 25;  // the paper's range, 0-25 m, one-metre steps

class RecorderNode {
 public:
  RecorderNode(ros::NodeHandle nh, ros::NodeHandle pnh)
      : pnh_(pnh),
        writer_(urgr_ros::param(pnh, "dataset", "")),
        use_recognizer_(urgr_ros::param(pnh, "use_recognizer", true)),
        require_person_(urgr_ros::param(pnh, "require_person", true)),
        save_rate_(urgr_ros::param(pnh, "save_rate", 5.0)),
        burst_(urgr_ros::param(pnh, "burst", 30)),
        image_format_(urgr_ros::param(pnh, "image_format", "png")),
        split_(urgr_ros::param(pnh, "split", "train")),
        operator_(urgr_ros::param(pnh, "operator", "")),
        environment_(urgr_ros::param(pnh, "environment", "")) {
    urgr_ros::requireInRange(pnh, "save_rate", save_rate_, 0.1, 100);
    urgr_ros::requireInRange(pnh, "burst", burst_, 1, 100000);
    if (image_format_ != "png" && image_format_ != "jpg") {
      throw urgr::Error("parameter " + pnh.resolveName("image_format") + " must be \"png\" or \"jpg\", got \"" +
                        image_format_ + "\"");
    }
    countExisting();
    readLabelParams();
    image_sub_ = nh.subscribe("camera/image_raw", 5, &RecorderNode::onImage, this);
    info_sub_ = nh.subscribe("camera/camera_info", 1, &RecorderNode::onInfo, this);
    if (use_recognizer_) gesture_sub_ = nh.subscribe("urgr/gesture", 10, &RecorderNode::onGesture, this);
    record_service_ = pnh.advertiseService("record", &RecorderNode::onRecord, this);
    ROS_INFO("recorder: dataset %s (%zu samples already), %s; %s", writer_.folder().c_str(), existing_,
             use_recognizer_ ? "person boxes from urgr/gesture" : "no person boxes (use_recognizer false)",
             ::isatty(STDIN_FILENO) ? "type h for help" : "use the ~record service");
  }

  void keyboard() {
    std::cout << help() << std::flush;
    std::string line;
    while (ros::ok() && std::getline(std::cin, line)) {
      std::istringstream words(line);
      std::string command;
      words >> command;
      std::lock_guard<std::mutex> lock(mutex_);
      if (command.empty()) {
        continue;
      } else if (command == "q") {
        ros::shutdown();
      } else if (command == "h") {
        std::cout << help();
      } else if (command == "c") {
        std::cout << counts();
      } else if (command == "r") {
        setRecording(!recording_, -1);
      } else if (command == "b") {
        int n = burst_;
        words >> n;
        setRecording(true, std::max(1, n));
      } else if (const auto gesture = urgr::gestureFromName(command)) {
        double metres = -1;
        std::string arm;
        words >> metres >> arm;
        if (!(metres >= 0 && metres <= 100) || (!arm.empty() && arm != "left" && arm != "right")) {
          std::cout << "usage: <gesture> <metres 0..100> [left|right]\n";
          continue;
        }
        gesture_ = *gesture;
        distance_m_ = metres;
        arm_ = arm;
        std::cout << "label: " << label() << "\n";
      } else {
        std::cout << "unknown command \"" << command << "\"\n" << help();
      }
      std::cout << std::flush;
    }
  }

 private:
  static std::string help() {
    return "recorder keys: <gesture> <metres> [left|right] (gestures: " + urgr::gestureNameList() +
           ")\n  r start/stop recording   b [N] record N frames   c counts   h help   q quit\n";
  }

  std::string label() const {
    std::ostringstream out;
    out << urgr::gestureName(gesture_) << " at " << distance_m_ << " m" << (arm_.empty() ? "" : ", " + arm_ + " arm");
    return out.str();
  }

  void readLabelParams() {
    const auto gesture = urgr::gestureFromName(urgr_ros::param(pnh_, "gesture", "none"));
    if (!gesture) throw urgr::Error("parameter " + pnh_.resolveName("gesture") + " is not a gesture name");
    const double distance = urgr_ros::param(pnh_, "distance_m", 0.0);
    urgr_ros::requireInRange(pnh_, "distance_m", distance, 0, 100);
    const std::string arm = urgr_ros::param(pnh_, "arm", "");
    if (!arm.empty() && arm != "left" && arm != "right") {
      throw urgr::Error("parameter " + pnh_.resolveName("arm") + " must be \"left\", \"right\" or \"\"");
    }
    gesture_ = *gesture;
    distance_m_ = distance;
    arm_ = arm;
  }

  bool onRecord(std_srvs::SetBool::Request& request, std_srvs::SetBool::Response& response) {
    std::lock_guard<std::mutex> lock(mutex_);
    try {
      if (request.data) readLabelParams();
    } catch (const urgr::Error& e) {
      response.success = false;
      response.message = e.what();
      return true;
    }
    setRecording(request.data, -1);
    response.success = true;
    response.message = (recording_ ? "recording " : "stopped; last label ") + label();
    return true;
  }

  void setRecording(bool on, int frames) {
    recording_ = on;
    frames_left_ = frames;
    std::cout << (on ? "recording " : "stopped: ") << label()
              << (on && frames > 0 ? " for " + std::to_string(frames) + " frames" : "") << "\n";
    if (!on) std::cout << counts();
    std::cout << std::flush;
  }

  void countExisting() {
    try {
      const urgr::Dataset dataset = urgr::Dataset::read(writer_.folder());
      for (const auto& r : dataset.records) count(r.gesture, r.distance_m);
      existing_ = dataset.records.size();
    } catch (const urgr::Error&) {
      existing_ = 0;  // a new dataset: no labels file yet
    }
  }

  // The metre column of a distance; beyond 25 m counts in the last column.
  static int metreOf(double distance) { return static_cast<int>(std::floor(std::min<double>(distance, kMetres))); }

  void count(urgr::Gesture gesture, double distance) {
    ++per_class_[gesture];
    if (std::isfinite(distance) && distance >= 0) ++per_metre_[gesture][metreOf(distance)];
  }

  // One row per class: its total and its count in each metre 0..25, so gaps show at a glance.
  std::string counts() const {
    std::ostringstream out;
    out << "counts        total |";
    for (int m = 0; m <= kMetres; ++m) out << std::setw(4) << m;
    out << "  (metre)\n";
    for (auto g : urgr::kAllGestures) {
      const auto total = per_class_.count(g) ? per_class_.at(g) : 0;
      out << std::left << std::setw(12) << urgr::gestureName(g) << std::right << std::setw(7) << total << " |";
      for (int m = 0; m <= kMetres; ++m) {
        const auto row = per_metre_.find(g);
        const long n = row != per_metre_.end() && row->second.count(m) ? row->second.at(m) : 0;
        out << std::setw(4) << n;
      }
      out << "\n";
    }
    if (no_person_ > 0) out << "frames not saved because no person was detected: " << no_person_ << "\n";
    return out.str();
  }

  void onInfo(const sensor_msgs::CameraInfoConstPtr& info) {
    std::lock_guard<std::mutex> lock(mutex_);
    const urgr::CameraIntrinsics c = urgr_ros::intrinsicsFromCameraInfo(*info);
    if (c.valid()) camera_ = c;
  }

  void onImage(const sensor_msgs::ImageConstPtr& image) {
    std::lock_guard<std::mutex> lock(mutex_);
    if (!recording_) return;
    if (!use_recognizer_) {
      save(image, nullptr);
      return;
    }
    // The frame and the recognizer's answer for it come over two connections, in either order (under
    // load the answer often wins): whichever comes first waits here for the other, matched by stamp.
    if (const auto gesture = takeMatch(pending_gestures_, image->header.stamp)) {
      saveMatched(image, *gesture);
    } else {
      keep(pending_images_, image);
    }
  }

  void onGesture(const urgr::GestureStampedConstPtr& gesture) {
    std::lock_guard<std::mutex> lock(mutex_);
    if (!recording_) return;
    if (const auto image = takeMatch(pending_images_, gesture->header.stamp)) {
      saveMatched(image, *gesture);
    } else {
      keep(pending_gestures_, gesture);
    }
  }

  /// The waiting message stamped `stamp` (null if none); it and every older one leave the queue.
  template <typename Ptr>
  static Ptr takeMatch(std::deque<Ptr>& queue, const ros::Time& stamp) {
    for (auto it = queue.begin(); it != queue.end(); ++it) {
      if ((*it)->header.stamp != stamp) continue;
      Ptr match = *it;
      queue.erase(queue.begin(), it + 1);
      return match;
    }
    return nullptr;
  }

  template <typename Ptr>
  static void keep(std::deque<Ptr>& queue, const Ptr& message) {
    queue.push_back(message);
    while (queue.size() > kPendingMax) queue.pop_front();
  }

  void saveMatched(const sensor_msgs::ImageConstPtr& image, const urgr::GestureStamped& gesture) {
    if (!gesture.user_found) {
      ++no_person_;
      ROS_WARN_THROTTLE(5, "recorder: no person detected in the frame: not saved (%ld so far)", no_person_);
      if (require_person_) return;
      save(image, nullptr);
      return;
    }
    save(image, &gesture);
  }

  void save(const sensor_msgs::ImageConstPtr& image, const urgr::GestureStamped* gesture) {
    if (!last_save_.isZero() && (image->header.stamp - last_save_).toSec() < 1.0 / save_rate_) return;
    cv::Mat bgr;
    try {
      bgr = cv_bridge::toCvCopy(image, sensor_msgs::image_encodings::BGR8)->image;
    } catch (const std::exception& e) {
      ROS_WARN_THROTTLE(5, "recorder: frame %s skipped: %s", image->encoding.c_str(), e.what());
      return;
    }
    urgr::DatasetRecord record;
    record.gesture = gesture_;
    record.distance_m = distance_m_;
    record.arm = arm_;
    record.split = split_;
    if (gesture != nullptr) {
      const auto& roi = gesture->user_roi;
      record.person_box = cv::Rect2d(roi.x_offset, roi.y_offset, roi.width, roi.height);
    }
    if (camera_.valid()) record.camera = camera_;
    record.extra = {{"source", "recorder"}, {"stamp", image->header.stamp.toSec()}};
    if (gesture != nullptr && gesture->hand_located) {
      // Where the running hand locator put the gesturing hand: a starting point for labelling
      // `hand_box` (training/label_hands.py), never a label itself. Training the locator on its own
      // guesses would teach it nothing.
      const auto& roi = gesture->hand_roi;
      record.extra["hand_proposal"] = {
          {"centre", {roi.x_offset + roi.width / 2.0, roi.y_offset + roi.height / 2.0}},
          {"region", {roi.x_offset, roi.y_offset, roi.width, roi.height}},
          {"confidence", gesture->hand_confidence}};
    }
    if (!operator_.empty()) record.extra["operator"] = operator_;
    if (!environment_.empty()) record.extra["environment"] = environment_;
    std::ostringstream name;
    name << "rec_" << image->header.stamp.sec << "_" << std::setw(9) << std::setfill('0') << image->header.stamp.nsec
         << "." << image_format_;
    try {
      writer_.add(name.str(), bgr, record);
    } catch (const urgr::Error& e) {
      ROS_ERROR_THROTTLE(5, "recorder: %s", e.what());
      return;
    }
    last_save_ = image->header.stamp;
    count(gesture_, distance_m_);
    ++saved_;
    if (saved_ % 10 == 0) {
      std::cout << "saved " << saved_ << " this session; " << urgr::gestureName(gesture_) << " at metre "
                << metreOf(distance_m_) << ": " << per_metre_[gesture_][metreOf(distance_m_)] << "\n" << std::flush;
    }
    if (frames_left_ > 0 && --frames_left_ == 0) setRecording(false, -1);
  }

  ros::NodeHandle pnh_;
  urgr::DatasetWriter writer_;
  bool use_recognizer_, require_person_;
  double save_rate_;
  int burst_;
  std::string image_format_, split_, operator_, environment_;

  std::mutex mutex_;
  bool recording_ = false;
  int frames_left_ = -1;
  urgr::Gesture gesture_ = urgr::Gesture::None;
  double distance_m_ = 0;
  std::string arm_;
  urgr::CameraIntrinsics camera_;
  static constexpr std::size_t kPendingMax = 30;  // ~1 s of frames at 30 Hz
  std::deque<sensor_msgs::ImageConstPtr> pending_images_;
  std::deque<urgr::GestureStampedConstPtr> pending_gestures_;
  ros::Time last_save_;
  std::size_t existing_ = 0;
  long saved_ = 0, no_person_ = 0;
  std::map<urgr::Gesture, long> per_class_;
  std::map<urgr::Gesture, std::map<int, long>> per_metre_;

  ros::Subscriber image_sub_, info_sub_, gesture_sub_;
  ros::ServiceServer record_service_;
};

}  // namespace

int main(int argc, char** argv) {
  ros::init(argc, argv, "recorder");
  ros::NodeHandle nh, pnh("~");
  try {
    if (urgr_ros::param(pnh, "dataset", "").empty()) {
      throw urgr::Error("parameter " + pnh.resolveName("dataset") + " (the dataset folder) must be set");
    }
    RecorderNode recorder(nh, pnh);
    ros::AsyncSpinner spinner(1);
    spinner.start();
    if (urgr_ros::param(pnh, "keyboard", true) && ::isatty(STDIN_FILENO)) {
      std::thread([&recorder] { recorder.keyboard(); }).detach();
    }
    ros::waitForShutdown();
  } catch (const std::exception& e) {
    ROS_FATAL("recorder: %s", e.what());
    return 1;
  }
  return 0;
}
