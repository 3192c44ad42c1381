// urgr_eval: accuracy of the recognizer on labelled frames, no ROS master needed. Reads a rosbag
// (an image topic + urgr/GestureLabel ground truth stamped like the frames it labels, optional
// camera_info) or a dataset folder (images + labels.jsonl), runs the same core Recognizer as
// urgr_node on every frame in order, and writes a report folder (report.json, CSVs, summary.md and,
// through scripts/plot_report.py, PNG plots).
//
//   urgr_eval (--bag FILE | --dataset DIR) [--out DIR] [--models DIR] [--detector F] [--hqnet F]
//             [--classifier F] [--image-topic T] [--label-topic T] [--camera-info-topic T]
//             [--bins LIST] [--split S] [--hfov-deg D] [--threads N] [--no-plots]
#include <unistd.h>

#include <chrono>
#include <cmath>
#include <cstring>
#include <filesystem>
#include <iomanip>
#include <iostream>
#include <limits>
#include <map>
#include <memory>
#include <mutex>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

#include <cv_bridge/cv_bridge.h>
#include <nlohmann/json.hpp>
#include <opencv2/core/utility.hpp>
#include <opencv2/imgcodecs.hpp>
#include <rosbag/bag.h>
#include <ros/message_traits.h>
#include <ros/serialization.h>
#include <rosbag/view.h>
#include <sensor_msgs/CameraInfo.h>
#include <sensor_msgs/CompressedImage.h>
#include <sensor_msgs/Image.h>
#include <sensor_msgs/image_encodings.h>

#include "urgr_ros/camera_info_conversion.hpp"
#include "command_line.hpp"
#include "urgr/GestureLabel.h"
#include "urgr/data/behavior_replay.hpp"
#include "urgr/data/dataset.hpp"
#include "urgr/common/error.hpp"
#include "urgr/data/evaluation.hpp"
#include "urgr/perception/pipelined_recognizer.hpp"
#include "urgr/perception/recognizer.hpp"
#include "urgr/common/package_files.hpp"

namespace {

namespace fs = std::filesystem;
namespace enc = sensor_msgs::image_encodings;
using nlohmann::json;
using Clock = std::chrono::steady_clock;

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

void usage(std::ostream& out) {
  out << "usage: urgr_eval (--bag FILE | --dataset DIR) [--out DIR] [--models DIR] [--detector F]\n"
         "                 [--hqnet F] [--classifier F | --hand-locator F --hand-classifier F]\n"
         "                 [--hand-mirror-read model|on|off] [--hand-quick-read on|off]\n"
         "                 [--image-topic T] [--label-topic T]\n"
         "                 [--camera-info-topic T] [--bins LIST] [--split S] [--hfov-deg D]\n"
         "                 [--threads N] [--no-plots] [--detect-every K] [--async [--rate HZ] [--max-search-age S]]\n"
         "                 [--predict-motion] [--tiles-untracked N] [--tiles-tracked N] [--window-input N]\n"
         "                 [--user-policy P] [--score-threshold T] [--user-start-score S] [--user-min-height-ratio R]\n"
         "                 [--max-missed N] [--behavior YAML]\n"
         "  --bag FILE           rosbag with images and urgr/GestureLabel ground truth (same header.stamp)\n"
         "  --dataset DIR        dataset folder: images + labels.jsonl (training/README.md)\n"
         "  --out DIR            report folder (default: urgr_eval_report)\n"
         "  --models DIR         models folder (default: " URGR_MODELS_DIR "): its recognizer.json names each\n"
         "                         stage's file (without one: person_detector, hqnet, gvit or hand_locator + hand_classifier .onnx)\n"
         "  --detector/--hqnet/--classifier F   an explicit model file (must load); \"\" or none = stage off\n"
         "  --hand-locator F --hand-classifier F  the hand stage instead of --classifier (both must load)\n"
         "  --pose F --hand-landmarks F  the body-pose and hand-landmark nets (none: off; the pose off takes the\n"
         "                       manifest's hand landmarks with it)\n"
         "  --hand-mirror-read M  model (as the hand classifier sidecar says), on or off: the locator read\n"
         "                       with its mirror image (~hand_mirror_read)\n"
         "  --hand-quick-read on|off  the manifest's quick read ahead of the hand stage (default on;\n"
         "                       ~hand_quick_read)\n"
         "  --image-topic T      sensor_msgs/Image or CompressedImage topic (default /camera/image_raw)\n"
         "  --label-topic T      urgr/GestureLabel topic (default /urgr/label)\n"
         "  --camera-info-topic T  sensor_msgs/CameraInfo topic for distances (default /camera/camera_info)\n"
         "  --bins LIST          distance bins in metres (default 2-5,5-10,10-15,15-20,20-25,25-28)\n"
         "  --split S            dataset: only records of this split (train/val/test; default: all)\n"
         "  --sequence           dataset: records are consecutive frames of one clip (keep tracking the user\n"
         "                       between them); by default each image is recognized on its own\n"
         "  --detect-every K     the person search on every Kth frame only; the frames between get the last\n"
         "                       search's boxes (default 1: every frame)\n"
         "  --predict-motion     with --detect-every/--async: move those boxes by their tracks' velocity\n"
         "  --[no-]follow-pose   with --detect-every/--async: the user's box follows the body pose between\n"
         "                       searches (~follow_pose; default on); with --async, --detect-every K offers\n"
         "                       the search every Kth frame only while the user is followed\n"
         "  --async              dataset --sequence: the person search on its own thread (as urgr_node's\n"
         "                       ~async_search), frames handed over at --rate HZ (default 30) in real time\n"
         "  --max-search-age S   --async: a frame whose newest search is older has no user (default 0.5)\n"
         "  --search-nice N      --async: the search thread's nice value above the process's (~async_search_nice)\n"
         "  --scene-cut-threshold T  --sequence: a frame whose grey thumbnail differs from the one before by more\n"
         "                       (mean, grey levels) is a scene cut: people forgotten, frame searched (default 8;\n"
         "                       0 = off; ~scene_cut_threshold)\n"
         "  --tiles-untracked N  zoomed tiles per search while no user is tracked (~tiles_per_frame; 9 = the\n"
         "                       whole 3x3 grid: a single image searched as a still scene over 5 frames would be)\n"
         "  --tiles-tracked N    zoomed tiles per search while the user is tracked (~tiles_per_frame_tracked)\n"
         "  --score-threshold T  person detector score a box needs, (0, 1] (~score_threshold; default 0.35);\n"
         "                       the tracked user's window takes ~window_score_threshold or T, the lower\n"
         "  --user-start-score S a person becomes the user once a box of theirs scored S (~user_start_score;\n"
         "                       default 0: any box the threshold keeps)\n"
         "  --user-min-height-ratio R  ... and only with a box at least R times as tall as wide\n"
         "                       (~user_min_height_ratio; default 0: any shape)\n"
         "  --user-policy P      who is the user among several people: highest_score (default), largest_box\n"
         "                       or gesturing (~user_policy; docs/PARAMETERS.md)\n"
         "  --max-missed N       frames an identity survives undetected where it was searched (~max_missed;\n"
         "                       default 8): a user lost for longer comes back as someone new\n"
         "  --window-input N     detector input side of the tracked user's window, a multiple of 32\n"
         "                       (~window_input_size; default 0 = the detector's own)\n"
         "  --behavior YAML      a bag or --sequence: replay the gestures through behavior_node's gesture filter\n"
         "                       with YAML's recognition params (e.g. config/behavior.yaml) and score what it\n"
         "                       lets through: right, another gesture, or an action while the truth was NONE\n"
         "  --hfov-deg D         without camera_info: assume a pinhole camera of this field of view (default 65)\n"
         "  --threads N          OpenCV threads (default 0 = OpenCV's choice)\n"
         "  --no-plots           do not run scripts/plot_report.py\n"
         "Exits 1 on an unreadable input or model (reason on stderr), 2 on bad usage.\n";
}

struct Options {
  std::string bag, dataset, out = "urgr_eval_report", models_dir = URGR_MODELS_DIR;
  urgr::tools::ModelFlags model_flags{"urgr_eval"};
  std::string image_topic = "/camera/image_raw", label_topic = "/urgr/label", info_topic = "/camera/camera_info";
  std::string bins, split;
  double hfov_deg = 65.0;
  int threads = 0;
  bool plots = true;
  bool sequence = false;  // dataset: the records are consecutive frames (keep tracking between them)
  urgr::PersonSearchSchedule search;
  double rate_hz = 30;    // --async: frames handed over at this rate, as by a camera
  std::optional<int> tiles_per_frame;
  std::optional<double> score_threshold;
  std::optional<double> user_start_score;
  std::optional<double> user_min_height_ratio;
  std::optional<urgr::UserPolicy> user_policy;
  std::optional<int> tiles_per_frame_tracked;
  std::optional<int> window_input_size;
  std::optional<int> max_missed;
  std::string behavior_config;  // --behavior: replay through the gesture filter of this config
};

std::string rooted(const std::string& topic) { return topic.empty() || topic[0] == '/' ? topic : "/" + topic; }

// A one-line progress bar on a terminal; nothing when stderr is a file or pipe (logs, CI).
class Progress {
 public:
  explicit Progress(std::size_t total) : total_(total), enabled_(::isatty(STDERR_FILENO) == 1), start_(Clock::now()) {}
  void update(std::size_t done) {
    if (!enabled_) return;
    const auto now = Clock::now();
    if (done < total_ && now - last_ < std::chrono::milliseconds(200)) return;
    last_ = now;
    const double elapsed = std::chrono::duration<double>(now - start_).count();
    const double fps = elapsed > 0 ? done / elapsed : 0;
    const int width = 30;
    const int filled = total_ ? static_cast<int>(width * done / total_) : width;
    std::cerr << "\r[" << std::string(filled, '#') << std::string(width - filled, ' ') << "] " << done << "/" << total_
              << std::fixed << std::setprecision(1) << "  " << fps << " fps";
    if (fps > 0 && done < total_) std::cerr << "  ETA " << static_cast<int>((total_ - done) / fps) << " s";
    std::cerr << "   " << std::flush;
    if (done >= total_) std::cerr << "\n";
  }

 private:
  std::size_t total_;
  bool enabled_;
  Clock::time_point start_, last_;
};

double msSince(Clock::time_point start) {
  return std::chrono::duration<double, std::milli>(Clock::now() - start).count();
}

// Runs the recognizer on one frame and fills the outcome; a frame the recognizer refuses is
// dropped, as urgr_node drops it.
void fillOutcome(const urgr::Recognition& r, urgr::FrameOutcome& outcome) {
  outcome.user_found = r.user_found();
  outcome.user_id = r.seenUserId();
  outcome.classified = r.classified;
  outcome.enhanced = r.enhanced;
  outcome.predicted = r.classified ? r.scores.gesture : urgr::Gesture::None;
  outcome.confidence = r.classified ? r.scores.confidence : 0.0;
  outcome.estimated_distance_m = r.position.range_m;
  if (r.user_found()) outcome.user_box = cv::Rect2d(r.persons[static_cast<std::size_t>(r.user)].box);
  for (const auto& person : r.persons) outcome.person_boxes.emplace_back(person.box);
  outcome.stage_ms["detect"] = r.ms.detect;
  outcome.stage_ms["total"] = r.ms.total;
  if (r.user_found() && (r.ms.crop > 0 || r.classified || r.enhanced)) outcome.stage_ms["crop"] = r.ms.crop;
  if (r.enhanced) outcome.stage_ms["enhance"] = r.ms.enhance;
  if (r.hand_located) outcome.stage_ms["locate_hand"] = r.ms.locate_hand;
  if (r.classified) outcome.stage_ms["classify"] = r.ms.classify;
}

void recognizeInto(urgr::Recognizer& recognizer, const cv::Mat& bgr, const urgr::CameraIntrinsics& camera,
                   urgr::FrameOutcome& outcome, std::map<std::string, long>& drop_reasons) {
  try {
    fillOutcome(recognizer.recognize(bgr, &camera), outcome);
  } catch (const urgr::Error& e) {
    outcome.dropped = true;
    ++drop_reasons[e.what()];
  }
}

// Frames through the recognizer, each outcome filled when its result comes: at once, or with --async
// from the pipeline's worker thread, the frames handed over at the camera rate in real time.
class FrameRunner {
 public:
  FrameRunner(const Options& o, const urgr::RecognizerConfig& config) : rate_hz_(o.rate_hz) {
    if (config.search.asynchronous) {
      pipeline_ = std::make_unique<urgr::PipelinedRecognizer>(config, [this](urgr::PipelinedResult&& r) { deliver(std::move(r)); });
    } else {
      sequential_ = std::make_unique<urgr::Recognizer>(config);
    }
  }
  urgr::Recognizer& recognizer() { return pipeline_ ? *pipeline_->recognizer() : *sequential_; }
  void reset() {
    if (pipeline_) pipeline_->reset(); else sequential_->reset();
  }

  /// Fills `outcome` (and counts a refused frame in `drop_reasons`) now or, asynchronously, by finish();
  /// both must stay where they are until then.
  void run(const cv::Mat& bgr, const urgr::CameraIntrinsics& camera, urgr::FrameOutcome& outcome,
           std::map<std::string, long>& drop_reasons) {
    if (!pipeline_) {
      recognizeInto(*sequential_, bgr, camera, outcome, drop_reasons);
      return;
    }
    if (submitted_ == 0) start_ = Clock::now();
    std::this_thread::sleep_until(start_ + std::chrono::duration<double>(submitted_ / rate_hz_));
    {
      std::lock_guard<std::mutex> lock(mutex_);
      waiting_[submitted_] = {&outcome, &drop_reasons};
    }
    pipeline_->submit(bgr, &camera, submitted_++);
  }
  /// Every outcome filled.
  void finish() {
    if (pipeline_) pipeline_->flush();
  }

 private:
  void deliver(urgr::PipelinedResult&& result) {
    std::lock_guard<std::mutex> lock(mutex_);
    const auto found = waiting_.find(result.tag);
    if (found == waiting_.end()) return;
    auto [outcome, drop_reasons] = found->second;
    waiting_.erase(found);
    if (result.ok()) {
      fillOutcome(result.recognition, *outcome);
    } else {
      outcome->dropped = true;
      ++(*drop_reasons)[result.error];
    }
  }

  double rate_hz_;
  std::unique_ptr<urgr::Recognizer> sequential_;
  std::mutex mutex_;
  std::map<std::uint64_t, std::pair<urgr::FrameOutcome*, std::map<std::string, long>*>> waiting_;
  std::uint64_t submitted_ = 0;
  Clock::time_point start_;
  std::unique_ptr<urgr::PipelinedRecognizer> pipeline_;  // last: delivers into waiting_ until it stops
};

std::string stampText(const ros::Time& stamp) {
  std::ostringstream out;
  out << stamp.sec << "." << std::setw(9) << std::setfill('0') << stamp.nsec;
  return out.str();
}

// The bag's topics and their types, for error messages.
std::string describeTopics(const rosbag::Bag& bag) {
  rosbag::View all(bag);
  std::map<std::string, std::string> topics;
  for (const auto* connection : all.getConnections()) topics[connection->topic] = connection->datatype;
  if (topics.empty()) return "the bag holds no messages";
  std::string text = "its topics:";
  for (const auto& [topic, type] : topics) text += " " + topic + " (" + type + ")";
  return text;
}

std::string topicType(const rosbag::Bag& bag, const std::string& topic) {
  rosbag::View view(bag, rosbag::TopicQuery(topic));
  const auto connections = view.getConnections();
  return connections.empty() ? "" : connections.front()->datatype;
}

// A message larger than this is not a camera frame of any sensible camera (a 4K RGB image is 25 MB).
constexpr std::uint32_t kMaxMessageBytes = 128u << 20;

// Walks a serialized message without allocating: every string and array length must fit in the bytes
// left. The ROS deserializer allocates an array's declared length before it checks that the bytes are
// there, so one flipped length byte in a 13.6 KB bag cost 1.4 GB and 12.8 s before "Buffer Overrun"
// (fuzz/regressions/eval_bag/corrupt_length_1_4GB_buffer_overrun); a larger one is an out-of-memory kill.
class SerializedLayout {
 public:
  SerializedLayout(const std::uint8_t* data, std::size_t size) : data_(data), left_(size) {}

  void skip(std::size_t bytes, const char* field) {
    if (bytes > left_) {
      throw urgr::Error(std::string("field ") + field + " needs " + std::to_string(bytes) + " bytes, the message has " +
                        std::to_string(left_) + " left");
    }
    data_ += bytes;
    left_ -= bytes;
  }
  std::uint32_t length(const char* field) {
    const std::uint8_t* at = data_;
    skip(4, field);
    std::uint32_t value = 0;
    std::memcpy(&value, at, 4);  // little endian, as ROS serializes
    return value;
  }
  void string(const char* field) { skip(length(field), field); }
  void array(std::size_t element_bytes, const char* field) {
    const std::uint32_t count = length(field);
    if (count > left_ / element_bytes) {
      throw urgr::Error(std::string("field ") + field + " declares " + std::to_string(count) + " elements of " +
                        std::to_string(element_bytes) + " byte(s), the message has " + std::to_string(left_) +
                        " bytes left");
    }
    skip(count * element_bytes, field);
  }
  void header() {
    skip(4 + 8, "header.seq/stamp");
    string("header.frame_id");
  }

 private:
  const std::uint8_t* data_;
  std::size_t left_;
};

template <class M>
bool isType(const rosbag::MessageInstance& m) {
  return m.getMD5Sum() == ros::message_traits::MD5Sum<M>::value();
}

// Throws urgr::Error naming the bag, topic and bag time when a message urgr_eval would deserialize
// is larger than kMaxMessageBytes or declares a string or array longer than its own bytes.
void checkSerialized(const rosbag::MessageInstance& m, const std::string& bag_path) {
  const auto where = [&] {
    std::ostringstream out;
    out << "bag " << bag_path << ": message on " << m.getTopic() << " (" << m.getDataType() << ") at bag time "
        << m.getTime().sec << "." << std::setw(9) << std::setfill('0') << m.getTime().nsec;
    return out.str();
  };
  const bool image = isType<sensor_msgs::Image>(m), compressed = isType<sensor_msgs::CompressedImage>(m),
             info = isType<sensor_msgs::CameraInfo>(m), label = isType<urgr::GestureLabel>(m);
  if (!image && !compressed && !info && !label) return;  // never instantiated: the type does not match
  std::vector<std::uint8_t> bytes;
  try {
    const std::uint32_t size = m.size();
    if (size > kMaxMessageBytes) {
      throw urgr::Error(where() + " is " + std::to_string(size) + " bytes, more than " +
                        std::to_string(kMaxMessageBytes >> 20) + " MiB: a corrupt bag");
    }
    bytes.resize(size);
    ros::serialization::OStream stream(bytes.data(), size);
    m.write(stream);
  } catch (const urgr::Error&) {
    throw;
  } catch (const std::exception& e) {  // rosbag's own read errors (a cut chunk) and stream overruns
    throw urgr::Error(where() + " cannot be read: " + e.what());
  }
  try {
    SerializedLayout layout(bytes.data(), bytes.size());
    layout.header();
    if (image) {
      layout.skip(4 + 4, "height/width");
      layout.string("encoding");
      layout.skip(1 + 4, "is_bigendian/step");
      layout.array(1, "data");
    } else if (compressed) {
      layout.string("format");
      layout.array(1, "data");
    } else if (info) {
      layout.skip(4 + 4, "height/width");
      layout.string("distortion_model");
      layout.array(8, "D");
      layout.skip(8 * (9 + 9 + 12) + 4 + 4 + 4 * 4 + 1, "K/R/P/binning/roi");
    } else {
      layout.skip(1, "gesture");
      layout.string("gesture_name");
      layout.skip(4, "distance");
      layout.string("arm");
    }
  } catch (const urgr::Error& e) {
    throw urgr::Error(where() + " is corrupt: " + e.what());
  }
}

// sensor_msgs/Image (8-bit colour or grey, like urgr_node accepts) or CompressedImage -> BGR.
cv::Mat toBgr(const rosbag::MessageInstance& m, ros::Time& stamp) {
  if (const auto image = m.instantiate<sensor_msgs::Image>()) {
    stamp = image->header.stamp;
    if (image->width == 0 || image->height == 0) throw urgr::Error("empty image");
    if ((!enc::isColor(image->encoding) && !enc::isMono(image->encoding)) || enc::bitDepth(image->encoding) != 8) {
      throw urgr::Error("encoding " + image->encoding + " is not an 8-bit colour or grey image");
    }
    try {
      return cv_bridge::toCvCopy(image, enc::BGR8)->image;
    } catch (const cv_bridge::Exception& e) {
      throw urgr::Error(std::string("cannot convert the image: ") + e.what());
    }
  }
  if (const auto compressed = m.instantiate<sensor_msgs::CompressedImage>()) {
    stamp = compressed->header.stamp;
    if (compressed->data.empty()) throw urgr::Error("empty " + compressed->format + " image");
    cv::Mat bgr;
    try {
      bgr = cv::imdecode(compressed->data, cv::IMREAD_COLOR);
    } catch (const cv::Exception& e) {
      throw urgr::Error("cannot decode the " + compressed->format + " image: " + e.what());
    }
    if (bgr.empty()) throw urgr::Error("cannot decode the " + compressed->format + " image");
    return bgr;
  }
  throw urgr::Error("not a sensor_msgs/Image or CompressedImage");
}

urgr::CameraIntrinsics fallbackCamera(const cv::Mat& bgr, double hfov_deg) {
  return urgr::CameraIntrinsics::fromFieldOfView(bgr.cols, bgr.rows, hfov_deg * M_PI / 180.0);
}

struct RunStats {
  std::size_t frames = 0;
  std::size_t unreadable = 0;  // dataset images that could not be read: an input error
  std::map<std::string, long> drop_reasons;
};

RunStats evaluateBag(const Options& o, urgr::Recognizer& recognizer, urgr::Evaluation& evaluation, json& context) {
  rosbag::Bag bag;
  try {
    bag.open(o.bag, rosbag::bagmode::Read);
  } catch (const rosbag::BagException& e) {
    throw urgr::Error("bag " + o.bag + ": " + e.what());
  }
  const std::string image_topic = rooted(o.image_topic), label_topic = rooted(o.label_topic),
                    info_topic = rooted(o.info_topic);
  const std::string image_type = topicType(bag, image_topic), label_type = topicType(bag, label_topic);
  if (image_type.empty()) throw urgr::Error("bag " + o.bag + " has no image topic " + image_topic + "; " + describeTopics(bag));
  if (image_type != "sensor_msgs/Image" && image_type != "sensor_msgs/CompressedImage") {
    throw urgr::Error("bag " + o.bag + ": " + image_topic + " is " + image_type +
                      ", not sensor_msgs/Image or sensor_msgs/CompressedImage");
  }
  if (label_type.empty()) {
    throw urgr::Error("bag " + o.bag + " has no label topic " + label_topic + " (urgr/GestureLabel); " + describeTopics(bag));
  }
  if (label_type != "urgr/GestureLabel") {
    throw urgr::Error("bag " + o.bag + ": " + label_topic + " is " + label_type + ", not urgr/GestureLabel");
  }
  const bool have_info = topicType(bag, info_topic) == "sensor_msgs/CameraInfo";
  if (!have_info) {
    std::cerr << "urgr_eval: no sensor_msgs/CameraInfo on " << info_topic << ": distances assume a pinhole camera of "
              << o.hfov_deg << " deg horizontal field of view\n";
  }

  std::map<ros::Time, urgr::GestureLabel> labels;
  for (const auto& m : rosbag::View(bag, rosbag::TopicQuery(label_topic))) {
    checkSerialized(m, o.bag);
    const auto label = m.instantiate<urgr::GestureLabel>();
    if (!label) continue;
    if (!urgr::gestureFromId(label->gesture)) {
      throw urgr::Error("bag " + o.bag + ": label at stamp " + stampText(label->header.stamp) + " has gesture id " +
                        std::to_string(label->gesture) + ", not one of 0..5");
    }
    if (!labels.emplace(label->header.stamp, *label).second) {
      std::cerr << "urgr_eval: two labels with stamp " << stampText(label->header.stamp) << ": the first one is used\n";
    }
  }

  std::vector<std::string> topics = {image_topic};
  if (have_info) topics.push_back(info_topic);
  rosbag::View frames_view(bag, rosbag::TopicQuery(image_topic));
  Progress progress(frames_view.size());
  RunStats stats;
  std::optional<urgr::CameraIntrinsics> bag_camera;
  std::map<ros::Time, bool> seen_labels;
  for (const auto& m : rosbag::View(bag, rosbag::TopicQuery(topics))) {
    checkSerialized(m, o.bag);
    if (m.getTopic() == info_topic) {
      if (const auto info = m.instantiate<sensor_msgs::CameraInfo>()) {
        const urgr::CameraIntrinsics camera = urgr_ros::intrinsicsFromCameraInfo(*info);
        if (camera.valid()) bag_camera = camera;
      }
      continue;
    }
    ++stats.frames;
    ros::Time stamp;
    cv::Mat bgr;
    const auto convert_start = Clock::now();
    std::string convert_error;
    try {
      bgr = toBgr(m, stamp);
    } catch (const urgr::Error& e) {
      convert_error = e.what();
    }
    const double convert_ms = msSince(convert_start);
    const auto label = labels.find(stamp);
    if (label == labels.end()) {
      // Unlabelled frames still run: a recognizer with state (tracking) must see every frame.
      if (convert_error.empty()) {
        try {
          recognizer.recognize(bgr, bag_camera ? &*bag_camera : nullptr);
        } catch (const urgr::Error&) {
        }
      }
      evaluation.addUnlabelled();
      progress.update(stats.frames);
      continue;
    }
    seen_labels[stamp] = true;
    urgr::FrameOutcome outcome;
    outcome.id = stampText(stamp);
    outcome.truth = *urgr::gestureFromId(label->second.gesture);
    outcome.true_distance_m = std::isfinite(label->second.distance) ? label->second.distance : kNaN;
    outcome.arm = label->second.arm;
    if (!convert_error.empty()) {
      outcome.dropped = true;
      ++stats.drop_reasons[convert_error];
    } else {
      const urgr::CameraIntrinsics camera = bag_camera ? *bag_camera : fallbackCamera(bgr, o.hfov_deg);
      recognizeInto(recognizer, bgr, camera, outcome, stats.drop_reasons);
      if (!outcome.dropped) outcome.stage_ms["convert"] = convert_ms;
    }
    evaluation.add(outcome);
    progress.update(stats.frames);
  }
  const long orphan_labels = static_cast<long>(labels.size() - seen_labels.size());
  context["bag"] = {{"image_topic", image_topic}, {"image_type", image_type}, {"label_topic", label_topic},
                    {"camera_info_topic", have_info ? json(info_topic) : json(nullptr)},
                    {"labels", labels.size()}, {"labels_without_frame", orphan_labels}};
  if (orphan_labels > 0) {
    std::cerr << "urgr_eval: " << orphan_labels << " labels have no frame with their stamp in " << image_topic << "\n";
  }
  return stats;
}

RunStats evaluateDataset(const Options& o, FrameRunner& runner, urgr::Evaluation& evaluation, json& context) {
  const urgr::Dataset dataset = urgr::Dataset::read(o.dataset);
  for (const auto& warning : dataset.warnings) std::cerr << "urgr_eval: " << warning << "\n";
  std::vector<const urgr::DatasetRecord*> records;
  for (const auto& r : dataset.records) {
    if (o.split.empty() || r.split == o.split) records.push_back(&r);
  }
  if (records.empty()) {
    throw urgr::Error("dataset " + o.dataset + ": no record" + (o.split.empty() ? "" : " of split \"" + o.split + "\""));
  }
  Progress progress(records.size());
  RunStats stats;
  std::vector<urgr::FrameOutcome> outcomes(records.size());  // filled in place, also asynchronously
  std::vector<double> read_ms(records.size());
  for (const urgr::DatasetRecord* r : records) {
    urgr::FrameOutcome& outcome = outcomes[stats.frames];
    const std::size_t index = stats.frames++;
    outcome.id = r->image;
    outcome.truth = r->gesture;
    outcome.true_distance_m = r->distance_m;
    outcome.arm = r->arm;
    outcome.true_box = r->person_box;
    const std::string path = dataset.pathOf(r->image);
    const auto read_start = Clock::now();
    const cv::Mat bgr = cv::imread(path, cv::IMREAD_COLOR);
    read_ms[index] = msSince(read_start);
    if (bgr.empty()) {
      if (stats.unreadable++ < 5) std::cerr << "urgr_eval: " << path << ": cannot read or decode the image\n";
      outcome.dropped = true;
      ++stats.drop_reasons["unreadable image file"];
    } else {
      // Unrelated images must not inherit each other's tracked user; a clip's frames should.
      if (!o.sequence) runner.reset();
      runner.run(bgr, r->camera ? *r->camera : fallbackCamera(bgr, o.hfov_deg), outcome, stats.drop_reasons);
    }
    progress.update(stats.frames);
  }
  runner.finish();
  for (std::size_t i = 0; i < outcomes.size(); ++i) {
    if (!outcomes[i].dropped) outcomes[i].stage_ms["convert"] = read_ms[i];
    evaluation.add(outcomes[i]);
  }
  context["dataset"] = {{"records", dataset.records.size()}, {"evaluated", records.size()},
                        {"split", o.split.empty() ? json(nullptr) : json(o.split)}};
  return stats;
}

std::string percentText(const std::optional<double>& value) {
  if (!value) return "-";
  std::ostringstream out;
  out << std::fixed << std::setprecision(1) << 100.0 * *value << "%";
  return out.str();
}

}  // namespace

int main(int argc, char** argv) {
  Options o;
  urgr::tools::CommandLine args("urgr_eval", argc, argv, usage);
  while (args.next()) {
    const std::string& arg = args.arg();
    if (arg == "-h" || arg == "--help") {
      usage(std::cout);
      return 0;
    } else if (arg == "--bag") {
      o.bag = args.value();
    } else if (arg == "--sequence") {
      o.sequence = true;
    } else if (arg == "--dataset") {
      o.dataset = args.value();
    } else if (arg == "--out") {
      o.out = args.value();
    } else if (arg == "--models") {
      o.models_dir = args.value();
    } else if (o.model_flags.take(arg, [&] { return args.value(); })) {
    } else if (arg == "--image-topic") {
      o.image_topic = args.value();
    } else if (arg == "--label-topic") {
      o.label_topic = args.value();
    } else if (arg == "--camera-info-topic") {
      o.info_topic = args.value();
    } else if (arg == "--bins") {
      o.bins = args.value();
    } else if (arg == "--split") {
      o.split = args.value();
    } else if (arg == "--hfov-deg") {
      o.hfov_deg = args.number(1, 179);
    } else if (arg == "--threads") {
      o.threads = args.integer(0, 64);
    } else if (arg == "--no-plots") {
      o.plots = false;
    } else if (arg == "--user-policy") {
      o.user_policy = args.userPolicy();
    } else if (arg == "--score-threshold") {
      o.score_threshold = args.number(0.01, 1);
    } else if (arg == "--user-min-height-ratio") {
      o.user_min_height_ratio = args.number(0, 10);
    } else if (arg == "--user-start-score") {
      o.user_start_score = args.number(0, 1);
    } else if (arg == "--tiles-untracked") {
      o.tiles_per_frame = args.integer(0, 64);
    } else if (arg == "--tiles-tracked") {
      o.tiles_per_frame_tracked = args.integer(0, 64);
    } else if (arg == "--max-missed") {
      o.max_missed = args.integer(0, 1000);
    } else if (arg == "--window-input") {
      o.window_input_size = args.integer(0, 4096);
    } else if (arg == "--detect-every") {
      o.search.detect_every = args.integer(1, 1000);
    } else if (arg == "--predict-motion") {
      o.search.predict_motion = true;
    } else if (arg == "--follow-pose") {
      o.search.follow_pose = true;
    } else if (arg == "--no-follow-pose") {
      o.search.follow_pose = false;
    } else if (arg == "--async") {
      o.search.asynchronous = true;
    } else if (arg == "--rate") {
      o.rate_hz = args.number(0.1, 1000);
    } else if (arg == "--max-search-age") {
      o.search.max_age_s = args.number(0.001, 60);
    } else if (arg == "--scene-cut-threshold") {
      o.search.scene_cut_threshold = args.number(0, 255);
    } else if (arg == "--search-nice") {
      o.search.search_nice = args.integer(0, 19);
    } else if (arg == "--behavior") {
      o.behavior_config = args.value();
    } else {
      args.unknown();
    }
  }
  if (o.bag.empty() == o.dataset.empty()) {
    std::cerr << "urgr_eval: give exactly one of --bag FILE or --dataset DIR\n";
    usage(std::cerr);
    return 2;
  }
  if (o.search.asynchronous && (o.dataset.empty() || !o.sequence)) {
    std::cerr << "urgr_eval: --async needs --dataset DIR --sequence (a clip)\n";
    usage(std::cerr);
    return 2;
  }
  if (!o.behavior_config.empty() && o.bag.empty() && !o.sequence) {
    std::cerr << "urgr_eval: --behavior needs frames in order: a --bag, or --dataset DIR --sequence\n";
    usage(std::cerr);
    return 2;
  }
  std::optional<urgr::RecognitionParams> behavior;
  if (!o.behavior_config.empty()) {
    try {
      behavior = urgr::loadBehaviorConfig(o.behavior_config).recognition;
    } catch (const urgr::Error& e) {
      std::cerr << "urgr_eval: --behavior: " << e.what() << "\n";
      return 1;
    }
  }
  urgr::EvaluationOptions eval_options;
  try {
    if (!o.bins.empty()) eval_options.bins = urgr::parseDistanceBins(o.bins);
  } catch (const urgr::Error& e) {
    std::cerr << "urgr_eval: --bins: " << e.what() << "\n";
    return 2;
  }

  urgr::RecognizerConfig config;
  try {
    o.model_flags.apply(o.models_dir, config);
  } catch (const urgr::Error& e) {
    std::cerr << "urgr_eval: " << e.what() << "\n";
    return 1;
  }
  config.detector.threads = o.threads;
  config.search = o.search;
  if (o.tiles_per_frame) config.finder.tiles_per_frame = *o.tiles_per_frame;
  if (o.score_threshold) config.detector.score_threshold = static_cast<float>(*o.score_threshold);
  if (o.user_policy) config.finder.policy = *o.user_policy;
  if (o.user_start_score) config.finder.user_start_score = static_cast<float>(*o.user_start_score);
  if (o.user_min_height_ratio) config.finder.user_min_height_ratio = *o.user_min_height_ratio;
  if (o.tiles_per_frame_tracked) config.finder.tiles_per_frame_tracked = *o.tiles_per_frame_tracked;
  if (o.window_input_size) config.finder.window_input_size = *o.window_input_size;
  if (o.max_missed) config.finder.max_missed = *o.max_missed;
  if (o.threads > 0) cv::setNumThreads(o.threads);

  json context;
  context["tool"] = "urgr_eval";
  context["mode"] = o.bag.empty() ? "dataset" : "bag";
  const bool frames_in_order = !o.bag.empty() || o.sequence;
  context["sequence"] = frames_in_order;
  context["search"] = {{"tiles_per_frame", config.finder.tiles_per_frame},
                       {"score_threshold", config.detector.score_threshold},
                       // as the person finder applies it: never stricter than the detector's
                       {"window_score_threshold", urgr::regionScoreThreshold(config.finder.window_score_threshold,
                                                                             config.detector.score_threshold)},
                       {"user_start_score", config.finder.user_start_score},
                       {"user_min_height_ratio", config.finder.user_min_height_ratio},
                       {"user_policy", urgr::userPolicyName(config.finder.policy)},
                       {"tiles_per_frame_tracked", config.finder.tiles_per_frame_tracked},
                       {"window_input_size", config.finder.window_input_size},
                       {"max_missed", config.finder.max_missed},
                       {"detect_every", o.search.detect_every}, {"predict_motion", o.search.predict_motion},
                       {"asynchronous", o.search.asynchronous}, {"max_age_s", o.search.max_age_s},
                       {"follow_pose", o.search.follow_pose},
                       {"scene_cut_threshold", o.search.scene_cut_threshold},
                       {"search_nice", o.search.search_nice},
                       {"rate_hz", o.search.asynchronous ? json(o.rate_hz) : json(nullptr)}};
  context["input"] = fs::absolute(o.bag.empty() ? o.dataset : o.bag).string();
  context["models"] = {{"detector", config.detector_model}, {"hqnet", config.hqnet_model},
                       {"classifier", config.classifier_model}, {"hand_locator", config.hand_locator_model},
                       {"hand_classifier", config.hand_classifier_model},
                       {"hand_mirror_read", urgr::mirrorReadName(config.hand_mirror_read)}};
  const auto start = Clock::now();
  try {
    FrameRunner runner(o, config);
    json stages = json::array();
    for (const auto& line : runner.recognizer().describeStages()) {
      std::cerr << "urgr_eval: " << line << "\n";
      stages.push_back(line);
    }
    context["stages"] = stages;
    urgr::Evaluation evaluation(eval_options);
    const RunStats stats = o.bag.empty() ? evaluateDataset(o, runner, evaluation, context)
                                         : evaluateBag(o, runner.recognizer(), evaluation, context);
    const double seconds = std::chrono::duration<double>(Clock::now() - start).count();
    context["frames_read"] = stats.frames;
    context["seconds"] = seconds;
    context["frames_per_second"] = seconds > 0 ? stats.frames / seconds : 0.0;
    context["drop_reasons"] = stats.drop_reasons;
    std::optional<urgr::UserIdentityRuns> identities;
    if (frames_in_order) {  // unrelated images start untracked: every user is identity 0
      identities = urgr::countUserIdentities(evaluation.frames());
      context["user_identities"] = urgr::toJson(*identities);
    }
    std::optional<urgr::BehaviorReplay> replay;
    if (behavior) {
      replay = urgr::replayBehavior(evaluation.frames(), *behavior);
      context["behavior_replay"] = {
          {"config", fs::absolute(o.behavior_config).string()},
          {"confidence_threshold", behavior->confidence_threshold}, {"agreement_k", behavior->agreement_k},
          {"agreement_n", behavior->agreement_n}, {"release_frames", behavior->release_frames},
          {"require_onset", behavior->require_onset},
          {"frames", replay->frames}, {"triggers", replay->triggers}, {"right", replay->right},
          {"another_gesture", replay->wrong_gesture}, {"on_none", replay->on_none},
          {"gesture_spans", replay->gesture_spans}, {"spans_with_right_trigger", replay->spans_with_right_trigger},
          {"triggered", replay->triggered}};
    }
    urgr::writeReport(o.out, evaluation, context);

    const urgr::EvaluationSummary s = evaluation.summarize();
    std::cout << "urgr_eval: " << stats.frames << " frames in " << std::fixed << std::setprecision(1) << seconds
              << " s; " << s.labelled << " labelled, " << s.unlabelled << " had no label (not scored), " << s.dropped
              << " dropped\n";
    for (const auto& [reason, count] : stats.drop_reasons) std::cout << "  dropped " << count << " x: " << reason << "\n";
    std::cout << "urgr_eval: accuracy " << percentText(s.accuracy) << " (" << s.correct << "/" << s.processed
              << "), detection rate " << percentText(s.detection_rate) << "\n";
    for (const auto& bin : s.per_bin) {
      std::cout << "  " << std::setw(7) << bin.bin.label() << " m: " << std::setw(6) << percentText(bin.accuracy)
                << " of " << bin.frames << "\n";
    }
    if (s.user_identity.checked > 0) {
      const auto& u = s.user_identity;
      std::cout << "urgr_eval: the user was the labelled person in " << percentText(u.labelled_rate) << " ("
                << u.labelled_person << "/" << u.checked << "); another person in " << u.other_person << " (in "
                << u.passed_over << " of them the labelled person was found and not chosen)\n";
    }
    if (identities) {
      std::cout << "urgr_eval: the user was " << identities->distinct << " identities over "
                << identities->frames_with_user << " frames with a user (" << identities->changes
                << " changes: lost and found again as someone new, or handed over)\n";
    }
    if (replay) {
      std::cout << "urgr_eval: behaviour replay (" << o.behavior_config << ": confidence >= "
                << behavior->confidence_threshold << ", " << behavior->agreement_k << " of " << behavior->agreement_n
                << " frames" << (behavior->require_onset ? ", onset required" : "") << "): " << replay->triggers
                << " gestures acted on: " << replay->right << " right, "
                << replay->wrong_gesture << " another gesture, " << replay->on_none << " while the truth was NONE; "
                << replay->spans_with_right_trigger << " of " << replay->gesture_spans
                << " gestures shown got their action\n";
    }
    std::cout << "urgr_eval: report in " << fs::absolute(o.out).string() << "\n";
    if (o.plots) {
      std::cout.flush();  // the script's lines come after ours
      const std::string why = urgr::plotReport(o.out, urgr::packageScript("plot_report.py", std::string(URGR_SOURCE_DIR) + "/scripts"));
      if (!why.empty()) std::cerr << "urgr_eval: no plots: " << why << "\n";
    }
    if (stats.unreadable > 0) {
      std::cerr << "urgr_eval: " << stats.unreadable << " image files could not be read (counted as dropped)\n";
      return 1;
    }
  } catch (const std::exception& e) {
    std::cerr << "urgr_eval: " << e.what() << "\n";
    return 1;
  }
  return 0;
}
