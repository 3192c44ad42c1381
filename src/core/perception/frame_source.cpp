#include "urgr/perception/frame_source.hpp"

#include <algorithm>
#include <cctype>
#include <filesystem>
#include <sys/stat.h>

#include <opencv2/imgcodecs.hpp>
#include <opencv2/videoio.hpp>

#include "urgr/common/error.hpp"

namespace urgr {
namespace {

namespace fs = std::filesystem;

bool hasImageExtension(const std::string& path) {
  std::string ext = fs::path(path).extension().string();
  std::transform(ext.begin(), ext.end(), ext.begin(), [](unsigned char c) { return std::tolower(c); });
  static const char* const kExtensions[] = {".png", ".jpg", ".jpeg", ".bmp", ".ppm", ".pgm", ".tif", ".tiff", ".webp"};
  return std::any_of(std::begin(kExtensions), std::end(kExtensions), [&](const char* e) { return ext == e; });
}

bool isDeviceSpec(const std::string& spec) {
  if (!spec.empty() && std::all_of(spec.begin(), spec.end(), [](unsigned char c) { return std::isdigit(c); })) {
    return true;
  }
  return spec.rfind("/dev/", 0) == 0;
}

class ImageFolderSource : public FrameSource {
 public:
  ImageFolderSource(std::string spec, std::vector<std::string> files, bool loop)
      : spec_(std::move(spec)), files_(std::move(files)), loop_(loop) {}

  FrameStatus read(cv::Mat& frame) override {
    if (next_ >= files_.size()) {
      if (!loop_) return FrameStatus::Ended;
      next_ = 0;
    }
    const std::string& file = files_[next_++];
    frame = cv::imread(file, cv::IMREAD_COLOR);
    if (frame.empty()) {
      error_ = "cannot decode image " + file;
      return FrameStatus::Skipped;
    }
    return FrameStatus::Ok;
  }
  bool live() const override { return false; }
  bool reopen() override { return true; }
  double nativeFps() const override { return 0; }
  std::string describe() const override {
    return "image folder " + spec_ + " (" + std::to_string(files_.size()) + " images)";
  }

 private:
  std::string spec_;
  std::vector<std::string> files_;
  bool loop_;
  std::size_t next_ = 0;
};

class CaptureSource : public FrameSource {
 public:
  CaptureSource(std::string spec, const FrameSourceOptions& options, bool device)
      : spec_(std::move(spec)), options_(options), device_(device) {
    if (!openCapture()) {
      throw Error(std::string(device_ ? "camera device " : "video file ") + spec_ + ": cannot be opened");
    }
  }

  FrameStatus read(cv::Mat& frame) override {
    if (!capture_.isOpened()) return device_ ? FrameStatus::Failed : FrameStatus::Ended;
    if (capture_.read(frame) && !frame.empty()) return FrameStatus::Ok;
    if (device_) {
      error_ = "camera device " + spec_ + " delivered no frame";
      capture_.release();
      return FrameStatus::Failed;
    }
    if (!options_.loop || ++restarts_without_frame_ > 1) return FrameStatus::Ended;
    capture_.set(cv::CAP_PROP_POS_FRAMES, 0);
    if (capture_.read(frame) && !frame.empty()) {
      restarts_without_frame_ = 0;
      return FrameStatus::Ok;
    }
    return FrameStatus::Ended;
  }
  bool live() const override { return device_; }
  bool reopen() override { return capture_.isOpened() || openCapture(); }
  double nativeFps() const override { return fps_; }
  std::string describe() const override { return std::string(device_ ? "camera device " : "video file ") + spec_; }

 private:
  bool openCapture() {
    if (device_) {
      const bool numeric = std::all_of(spec_.begin(), spec_.end(), [](unsigned char c) { return std::isdigit(c); });
      if (numeric) {
        capture_.open(std::stoi(spec_), cv::CAP_V4L2);
      } else {
        capture_.open(spec_, cv::CAP_V4L2);
      }
      if (capture_.isOpened()) {
        if (options_.width > 0) capture_.set(cv::CAP_PROP_FRAME_WIDTH, options_.width);
        if (options_.height > 0) capture_.set(cv::CAP_PROP_FRAME_HEIGHT, options_.height);
        if (options_.device_fps > 0) capture_.set(cv::CAP_PROP_FPS, options_.device_fps);
      }
    } else {
      capture_.open(spec_);
    }
    if (capture_.isOpened()) fps_ = capture_.get(cv::CAP_PROP_FPS);
    return capture_.isOpened();
  }

  std::string spec_;
  FrameSourceOptions options_;
  bool device_;
  cv::VideoCapture capture_;
  double fps_ = 0;
  int restarts_without_frame_ = 0;
};

}  // namespace

std::vector<std::string> listImages(const std::string& folder_or_glob) {
  std::vector<cv::String> found;
  std::error_code ec;
  if (fs::is_directory(folder_or_glob, ec)) {
    for (const auto& entry : fs::directory_iterator(folder_or_glob, ec)) {
      if (entry.is_regular_file(ec) && hasImageExtension(entry.path().string())) found.push_back(entry.path().string());
    }
  } else if (folder_or_glob.find('*') != std::string::npos || folder_or_glob.find('?') != std::string::npos) {
    try {
      cv::glob(folder_or_glob, found, false);
    } catch (const cv::Exception&) {
      found.clear();  // a pattern in a missing folder: reported by the caller as "no images"
    }
  }
  std::vector<std::string> files;
  for (const auto& f : found) {
    if (hasImageExtension(f)) files.emplace_back(f);
  }
  std::sort(files.begin(), files.end());
  return files;
}

std::unique_ptr<FrameSource> FrameSource::open(const std::string& spec, const FrameSourceOptions& options) {
  if (spec.empty()) throw Error("frame source is empty: give a device index, /dev path, video file or image folder");
  if (isDeviceSpec(spec)) return std::make_unique<CaptureSource>(spec, options, true);
  std::error_code ec;
  const bool pattern = spec.find('*') != std::string::npos || spec.find('?') != std::string::npos;
  if (pattern || fs::is_directory(spec, ec)) {
    auto files = listImages(spec);
    if (files.empty()) throw Error("image folder " + spec + ": holds no image files");
    return std::make_unique<ImageFolderSource>(spec, std::move(files), options.loop);
  }
  if (!fs::exists(spec, ec)) throw Error("frame source " + spec + ": no such file, folder or device");
  return std::make_unique<CaptureSource>(spec, options, false);
}

}  // namespace urgr
