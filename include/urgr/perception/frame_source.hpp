// Where camera frames come from: a V4L2 device (index or /dev path), a video file, or an image
// folder / glob. ROS-free so the camera node, urgr_bench and urgr_eval share it.
#pragma once

#include <memory>
#include <string>
#include <vector>

#include <opencv2/core.hpp>

namespace urgr {

struct FrameSourceOptions {
  bool loop = false;    // files and folders: start again at the end
  int width = 0;        // devices: requested capture size (0 = driver default)
  int height = 0;
  double device_fps = 0;  // devices: requested rate (0 = driver default)
};

enum class FrameStatus {
  Ok,        // `frame` holds a new image
  Skipped,   // a file in a folder could not be decoded: `error()` says which; the next read goes on
  Failed,    // a live device delivered nothing: retry later (reopen())
  Ended,     // a file or folder is exhausted and loop is off
};

class FrameSource {
 public:
  virtual ~FrameSource() = default;

  /// Opens `spec`: a number ("0") or /dev path is a V4L2 device, a folder or a pattern with '*'
  /// lists images (sorted by name), anything else is a video file. Throws urgr::Error naming the
  /// source when it cannot be opened or holds no image.
  static std::unique_ptr<FrameSource> open(const std::string& spec, const FrameSourceOptions& options);

  virtual FrameStatus read(cv::Mat& frame) = 0;
  virtual bool live() const = 0;             // a camera: frames cannot be replayed
  virtual bool reopen() = 0;                 // after Failed; false when it still cannot be opened
  virtual double nativeFps() const = 0;      // 0 when unknown (folders)
  virtual std::string describe() const = 0;  // for logs
  const std::string& error() const { return error_; }

 protected:
  std::string error_;
};

/// The image files a folder or glob names, sorted; empty when none. Exposed for tests.
std::vector<std::string> listImages(const std::string& folder_or_glob);

}  // namespace urgr
