// urgr_dataset_bag: dataset folder <-> rosbag, lossless both ways.
//
//   urgr_dataset_bag to-bag DATASET BAG [--rate HZ] [--start SEC] [--split S] [--frame-id F] [--hfov-deg D]
//   urgr_dataset_bag to-dataset BAG DATASET
//   (both: [--image-topic T] [--label-topic T] [--camera-info-topic T])
//
// A bag made from a dataset holds, per record, stamped start + i / rate: the image as raw bgr8
// sensor_msgs/Image (never JPEG: the pixels come back unchanged), camera_info (the record's
// "camera", else a pinhole camera of --hfov-deg), a urgr/GestureLabel, the whole label line as a
// std_msgs/String on /urgr/label_record and the high-resolution pair on /urgr/hr_image. Back to a
// dataset, images are written as PNG and each label line is the recorded one (only the image paths
// change); a bag recorded elsewhere (no label_record) gets its lines from GestureLabel + camera_info.
#include <cmath>
#include <filesystem>
#include <iostream>
#include <limits>
#include <map>
#include <set>
#include <string>

#include <cv_bridge/cv_bridge.h>
#include <nlohmann/json.hpp>
#include <opencv2/imgcodecs.hpp>
#include <rosbag/bag.h>
#include <rosbag/view.h>
#include <sensor_msgs/CameraInfo.h>
#include <sensor_msgs/Image.h>
#include <sensor_msgs/image_encodings.h>
#include <std_msgs/String.h>

#include "command_line.hpp"
#include "urgr_ros/camera_info_conversion.hpp"
#include "urgr/GestureLabel.h"
#include "urgr/data/dataset.hpp"
#include "urgr/common/error.hpp"

namespace {

namespace fs = std::filesystem;
namespace enc = sensor_msgs::image_encodings;
using nlohmann::json;

constexpr const char* kRecordTopic = "/urgr/label_record";
constexpr const char* kHrTopic = "/urgr/hr_image";

void usage(std::ostream& out) {
  out << "usage: urgr_dataset_bag to-bag DATASET BAG [--rate HZ] [--start SEC] [--split S] [--frame-id F]\n"
         "                        [--hfov-deg D] [--image-topic T] [--label-topic T] [--camera-info-topic T]\n"
         "       urgr_dataset_bag to-dataset BAG DATASET [--image-topic T] [--label-topic T] [--camera-info-topic T]\n"
         "  --rate HZ            stamps of consecutive records (default 10)\n"
         "  --start SEC          stamp of the first record (default 100)\n"
         "  --split S            only records of this split (default: all)\n"
         "  --frame-id F         header.frame_id (default camera_optical_frame)\n"
         "  --hfov-deg D         camera_info for records without \"camera\" (default 65)\n"
         "  topics default to /camera/image_raw, /urgr/label, /camera/camera_info\n"
         "Exits 1 on unreadable input, 2 on bad usage.\n";
}

struct Options {
  std::string mode, from, to;
  double rate = 10, start = 100, hfov_deg = 65;
  std::string split, frame_id = "camera_optical_frame";
  std::string image_topic = "/camera/image_raw", label_topic = "/urgr/label", info_topic = "/camera/camera_info";
};

sensor_msgs::CameraInfo cameraInfo(const urgr::CameraIntrinsics& c, const std_msgs::Header& header) {
  sensor_msgs::CameraInfo info = urgr_ros::cameraInfoFromIntrinsics(c);
  info.header = header;
  return info;
}

sensor_msgs::ImagePtr imageMessage(const cv::Mat& bgr, const std_msgs::Header& header) {
  return cv_bridge::CvImage(header, enc::BGR8, bgr).toImageMsg();
}

int datasetToBag(const Options& o) {
  const urgr::Dataset dataset = urgr::Dataset::read(o.from);
  for (const auto& warning : dataset.warnings) std::cerr << "urgr_dataset_bag: " << warning << "\n";
  rosbag::Bag bag;
  try {
    bag.open(o.to, rosbag::bagmode::Write);
  } catch (const rosbag::BagException& e) {
    throw urgr::Error("bag " + o.to + ": " + e.what());
  }
  std::size_t written = 0;
  for (const urgr::DatasetRecord& r : dataset.records) {
    if (!o.split.empty() && r.split != o.split) continue;
    const std::string path = dataset.pathOf(r.image);
    const cv::Mat bgr = cv::imread(path, cv::IMREAD_COLOR);
    if (bgr.empty()) throw urgr::Error(path + " (labels.jsonl line " + std::to_string(r.line) + "): cannot read the image");
    std_msgs::Header header;
    header.seq = static_cast<uint32_t>(written);
    header.stamp = ros::Time(o.start + static_cast<double>(written) / o.rate);
    header.frame_id = o.frame_id;

    bag.write(o.image_topic, header.stamp, imageMessage(bgr, header));
    const urgr::CameraIntrinsics camera =
        r.camera ? *r.camera : urgr::CameraIntrinsics::fromFieldOfView(bgr.cols, bgr.rows, o.hfov_deg * M_PI / 180.0);
    bag.write(o.info_topic, header.stamp, cameraInfo(camera, header));
    urgr::GestureLabel label;
    label.header = header;
    label.gesture = static_cast<uint8_t>(urgr::gestureId(r.gesture));
    label.gesture_name = std::string(urgr::gestureName(r.gesture));
    label.distance = std::isfinite(r.distance_m) ? static_cast<float>(r.distance_m) : std::numeric_limits<float>::quiet_NaN();
    label.arm = r.arm;
    bag.write(o.label_topic, header.stamp, label);
    std_msgs::String record;
    record.data = r.toJson().dump();
    bag.write(kRecordTopic, header.stamp, record);
    if (!r.hr_image.empty()) {
      const cv::Mat hr = cv::imread(dataset.pathOf(r.hr_image), cv::IMREAD_COLOR);
      if (hr.empty()) throw urgr::Error(dataset.pathOf(r.hr_image) + ": cannot read the high-resolution image");
      bag.write(kHrTopic, header.stamp, imageMessage(hr, header));
    }
    ++written;
  }
  bag.close();
  if (written == 0) throw urgr::Error("dataset " + o.from + ": no record" + (o.split.empty() ? "" : " of split " + o.split));
  std::cout << "urgr_dataset_bag: " << written << " records of " << o.from << " -> " << o.to << " (" << o.image_topic
            << ", " << o.info_topic << ", " << o.label_topic << ", " << kRecordTopic << ")\n";
  return 0;
}

cv::Mat bgrOf(const sensor_msgs::ImageConstPtr& image) {
  if ((!enc::isColor(image->encoding) && !enc::isMono(image->encoding)) || enc::bitDepth(image->encoding) != 8) {
    throw urgr::Error("encoding " + image->encoding + " is not an 8-bit colour or grey image");
  }
  return cv_bridge::toCvCopy(image, enc::BGR8)->image;
}

// A free file name for a sample: the recorded image's stem when it has one, as PNG.
std::string sampleName(const json& record, std::size_t index, const urgr::DatasetWriter& writer,
                       std::set<std::string>& used) {
  std::string stem;
  if (record.contains("image") && record["image"].is_string()) stem = fs::path(record["image"].get<std::string>()).stem().string();
  if (stem.empty()) stem = "frame_" + std::to_string(index);
  std::string name = stem + ".png";
  for (int n = 1; used.count(name) || writer.exists(name); ++n) name = stem + "_" + std::to_string(n) + ".png";
  used.insert(name);
  return name;
}

int bagToDataset(const Options& o) {
  rosbag::Bag bag;
  try {
    bag.open(o.from, rosbag::bagmode::Read);
  } catch (const rosbag::BagException& e) {
    throw urgr::Error("bag " + o.from + ": " + e.what());
  }
  std::map<ros::Time, urgr::GestureLabel> labels;
  for (const auto& m : rosbag::View(bag, rosbag::TopicQuery(o.label_topic))) {
    if (const auto label = m.instantiate<urgr::GestureLabel>()) labels.emplace(label->header.stamp, *label);
  }
  std::map<ros::Time, json> records;
  for (const auto& m : rosbag::View(bag, rosbag::TopicQuery(kRecordTopic))) {
    if (const auto text = m.instantiate<std_msgs::String>()) records[m.getTime()] = json::parse(text->data);
  }
  std::map<ros::Time, sensor_msgs::ImageConstPtr> hr_images;
  for (const auto& m : rosbag::View(bag, rosbag::TopicQuery(kHrTopic))) {
    if (const auto image = m.instantiate<sensor_msgs::Image>()) hr_images[image->header.stamp] = image;
  }
  rosbag::View frames(bag, rosbag::TopicQuery({o.image_topic, o.info_topic}));
  if (rosbag::View(bag, rosbag::TopicQuery(o.image_topic)).size() == 0) {
    throw urgr::Error("bag " + o.from + " has no sensor_msgs/Image on " + o.image_topic);
  }
  if (labels.empty()) throw urgr::Error("bag " + o.from + " has no urgr/GestureLabel on " + o.label_topic);

  urgr::DatasetWriter writer(o.to);
  std::set<std::string> used;
  std::optional<urgr::CameraIntrinsics> camera;
  std::size_t written = 0, unlabelled = 0, index = 0;
  for (const auto& m : frames) {
    if (m.getTopic() == o.info_topic) {
      if (const auto info = m.instantiate<sensor_msgs::CameraInfo>()) {
        const urgr::CameraIntrinsics c = urgr_ros::intrinsicsFromCameraInfo(*info);
        if (c.valid()) camera = c;
      }
      continue;
    }
    const auto image = m.instantiate<sensor_msgs::Image>();
    if (!image) throw urgr::Error("bag " + o.from + ": " + o.image_topic + " is not sensor_msgs/Image");
    ++index;
    const auto label = labels.find(image->header.stamp);
    if (label == labels.end()) {
      ++unlabelled;
      continue;
    }
    urgr::DatasetRecord record;
    const auto recorded = records.find(image->header.stamp);
    if (recorded != records.end()) {
      record = urgr::DatasetRecord::fromJson(recorded->second, o.from + " " + kRecordTopic);
    } else {
      record.gesture = *urgr::gestureFromId(label->second.gesture);
      record.distance_m = std::isfinite(label->second.distance) ? label->second.distance : std::nan("");
      record.arm = label->second.arm;
      record.camera = camera;
      record.extra["stamp"] = image->header.stamp.toSec();
    }
    const cv::Mat bgr = bgrOf(image);
    cv::Mat hr;
    const auto hr_image = hr_images.find(image->header.stamp);
    if (hr_image != hr_images.end()) hr = bgrOf(hr_image->second);
    writer.add(sampleName(recorded != records.end() ? recorded->second : json(), index, writer, used), bgr, record, hr);
    ++written;
  }
  std::cout << "urgr_dataset_bag: " << written << " labelled frames of " << o.from << " -> " << o.to;
  if (unlabelled > 0) std::cout << " (" << unlabelled << " frames without a label skipped)";
  std::cout << "\n";
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  Options o;
  std::vector<std::string> positional;
  urgr::tools::CommandLine args("urgr_dataset_bag", argc, argv, usage);
  while (args.next()) {
    const std::string& arg = args.arg();
    if (arg == "-h" || arg == "--help") {
      usage(std::cout);
      return 0;
    } else if (arg == "--rate") {
      o.rate = args.number(0.001, 10000);
    } else if (arg == "--start") {
      o.start = args.number(0.001, 4e9);
    } else if (arg == "--hfov-deg") {
      o.hfov_deg = args.number(1, 179);
    } else if (arg == "--split") {
      o.split = args.value();
    } else if (arg == "--frame-id") {
      o.frame_id = args.value();
    } else if (arg == "--image-topic") {
      o.image_topic = args.value();
    } else if (arg == "--label-topic") {
      o.label_topic = args.value();
    } else if (arg == "--camera-info-topic") {
      o.info_topic = args.value();
    } else if (args.isFlag()) {
      args.unknown();
    } else {
      positional.push_back(arg);
    }
  }
  if (positional.size() != 3 || (positional[0] != "to-bag" && positional[0] != "to-dataset")) {
    usage(std::cerr);
    return 2;
  }
  o.mode = positional[0];
  o.from = positional[1];
  o.to = positional[2];
  try {
    return o.mode == "to-bag" ? datasetToBag(o) : bagToDataset(o);
  } catch (const std::exception& e) {
    std::cerr << "urgr_dataset_bag: " << e.what() << "\n";
    return 1;
  }
}
