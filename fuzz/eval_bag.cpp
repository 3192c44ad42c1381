#include "eval_bag.hpp"

#include <filesystem>
#include <fstream>

#include <rosbag/bag.h>
#include <sensor_msgs/CameraInfo.h>
#include <sensor_msgs/CompressedImage.h>
#include <sensor_msgs/Image.h>
#include <std_msgs/String.h>

#include "fuzz_input.hpp"
#include "urgr/GestureLabel.h"

namespace urgr_fuzz {
namespace {

const char* const kEncodings[] = {"bgr8", "rgb8", "mono8", "bgra8", "rgba8", "mono16", "16UC1", "32FC1",
                                  "8UC3", "bayer_rggb8", "yuv422", "", "nonsense"};

// Few distinct stamps, so frames and labels collide, repeat and go missing.
ros::Time takeStamp(FuzzInput& in) {
  return ros::Time(1 + static_cast<std::uint32_t>(in.takeInRange(0, 15)), static_cast<std::uint32_t>(in.takeInRange(0, 3)) * 1000);
}

sensor_msgs::Image takeImage(FuzzInput& in, const ros::Time& stamp) {
  sensor_msgs::Image image;
  image.header.stamp = stamp;
  image.width = static_cast<std::uint32_t>(in.takeInRange(0, 96));
  image.height = static_cast<std::uint32_t>(in.takeInRange(0, 96));
  image.encoding = kEncodings[in.takeInRange(0, std::size(kEncodings) - 1)];
  const int bytes_per_pixel = static_cast<int>(in.takeInRange(1, 4));
  image.step = image.width * static_cast<std::uint32_t>(bytes_per_pixel) +
               (in.takeBool() ? static_cast<std::uint32_t>(in.takeInRange(0, 8)) : 0);
  // Usually the size the header implies, sometimes anything.
  const std::size_t declared = static_cast<std::size_t>(image.step) * image.height;
  const std::size_t length = in.takeBool() ? static_cast<std::size_t>(in.takeInRange(0, 4096)) : declared;
  const std::string pixels = in.takeString(64);
  image.data.resize(length);
  for (std::size_t i = 0; i < length; ++i) {
    image.data[i] = pixels.empty() ? static_cast<std::uint8_t>(i) : static_cast<std::uint8_t>(pixels[i % pixels.size()]);
  }
  return image;
}

}  // namespace

void writeFuzzBag(const std::uint8_t* data, std::size_t size, const std::string& path) {
  FuzzInput in(data, size);
  const int messages = static_cast<int>(in.takeInRange(0, 24));
  {
    rosbag::Bag bag(path, rosbag::bagmode::Write);
    if (in.takeBool()) bag.setCompression(in.takeBool() ? rosbag::compression::BZ2 : rosbag::compression::LZ4);
    for (int i = 0; i < messages && in.remaining() > 0; ++i) {
      const ros::Time stamp = takeStamp(in);
      // Write times out of order now and then, as a bag merged from two recordings has them.
      const ros::Time written = in.takeBool() ? stamp : ros::Time(stamp.sec + 20, 0);
      switch (in.takeInRange(0, 5)) {
        case 0:
        case 1:
          bag.write("/camera/image_raw", written, takeImage(in, stamp));
          break;
        case 2: {
          sensor_msgs::CompressedImage compressed;
          compressed.header.stamp = stamp;
          compressed.format = in.takeBool() ? "jpeg" : "png";
          const std::string bytes = in.takeString(200);
          compressed.data.assign(bytes.begin(), bytes.end());
          bag.write("/camera/image_raw", written, compressed);
          break;
        }
        case 3: {
          urgr::GestureLabel label;
          label.header.stamp = stamp;
          label.gesture = in.take<std::uint8_t>() % 8;  // 6 and 7 are not gestures
          label.gesture_name = in.takeString(12);
          label.distance = in.take<float>();
          label.arm = in.takeString(6);
          bag.write("/urgr/label", written, label);
          break;
        }
        case 4: {
          sensor_msgs::CameraInfo info;
          info.header.stamp = stamp;
          for (double& k : info.K) k = in.takeBool() ? in.take<double>() : static_cast<double>(in.takeInRange(0, 800));
          info.width = in.take<std::uint32_t>();
          info.height = in.take<std::uint32_t>();
          bag.write("/camera/camera_info", written, info);
          break;
        }
        default: {  // a message of the wrong type on one of the topics urgr_eval reads
          std_msgs::String text;
          text.data = in.takeString(16);
          static const char* const topics[] = {"/camera/image_raw", "/urgr/label", "/camera/camera_info"};
          bag.write(topics[in.takeInRange(0, 2)], written, text);
          break;
        }
      }
    }
  }
  // Cut the file short (a recorder killed mid-write) and overwrite some bytes (a bad disk or link).
  const auto full_size = std::filesystem::file_size(path);
  const bool truncate = in.takeBool();
  const auto cut = static_cast<std::uintmax_t>(in.takeInRange(0, 10000)) * full_size / 10000;
  const int flips = static_cast<int>(in.takeInRange(0, 4));
  std::fstream file(path, std::ios::in | std::ios::out | std::ios::binary);
  for (int i = 0; i < flips && full_size > 0; ++i) {
    file.seekp(static_cast<std::streamoff>(in.take<std::uint32_t>() % full_size));
    file.put(static_cast<char>(in.take<std::uint8_t>()));
  }
  file.close();
  if (truncate) std::filesystem::resize_file(path, cut);
}

std::vector<std::string> evalArguments(const std::string& bag, const std::string& out_dir,
                                       const std::string& eval_models) {
  return {"--bag", bag, "--out", out_dir, "--detector", "", "--hqnet", "",
          "--classifier", eval_models + "/colour_classifier.onnx", "--no-plots", "--threads", "1"};
}

}  // namespace urgr_fuzz
