#include "urgr/perception/scene_cut.hpp"

#include <cmath>
#include <string>

#include <opencv2/imgproc.hpp>

#include "urgr/common/error.hpp"

namespace urgr {
namespace {

// Small enough to cost nothing, large enough that a person walking or waving moves few of its pixels.
const cv::Size kThumbnail(40, 30);

}  // namespace

SceneCutDetector::SceneCutDetector(double threshold) : threshold_(threshold) {
  if (!std::isfinite(threshold) || threshold < 0 || threshold > 255) {
    throw Error("scene_cut_threshold must be in [0, 255] grey levels (0: off), got " + std::to_string(threshold));
  }
}

bool SceneCutDetector::isCut(const cv::Mat& bgr) {
  if (!enabled() || bgr.empty() || bgr.depth() != CV_8U || (bgr.channels() != 1 && bgr.channels() != 3)) {
    return false;  // the recognizer refuses such a frame with its own error
  }
  // Shrink first: the grey conversion then runs on 1,200 pixels, not the whole frame.
  if (bgr.channels() == 3) {
    cv::resize(bgr, small_, kThumbnail, 0, 0, cv::INTER_AREA);
    cv::cvtColor(small_, thumbnail_, cv::COLOR_BGR2GRAY);
  } else {
    cv::resize(bgr, thumbnail_, kThumbnail, 0, 0, cv::INTER_AREA);
  }
  const bool first = previous_.empty() || bgr.size() != frame_size_;
  last_difference_ = first ? 0.0 : cv::norm(thumbnail_, previous_, cv::NORM_L1) / static_cast<double>(kThumbnail.area());
  thumbnail_.copyTo(previous_);
  frame_size_ = bgr.size();
  return first || last_difference_ > threshold_;
}

void SceneCutDetector::reset() {
  previous_.release();
  frame_size_ = cv::Size();
  last_difference_ = 0;
}

}  // namespace urgr
