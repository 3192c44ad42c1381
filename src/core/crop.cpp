#include "urgr/crop.hpp"

#include <cmath>
#include <sstream>

#include <opencv2/imgproc.hpp>

#include "urgr/error.hpp"

namespace urgr {

cv::Rect cropRegion(const cv::Rect2f& box, const cv::Size& frame_size, double a) {
  if (!(a > 0.0) || !std::isfinite(a)) {
    std::ostringstream msg;
    msg << "crop ratio a must be a positive number, got " << a;
    throw Error(msg.str());
  }
  if (!std::isfinite(box.x) || !std::isfinite(box.y) || !std::isfinite(box.width) ||
      !std::isfinite(box.height) || box.width < 0 || box.height < 0) {
    std::ostringstream msg;
    msg << "person box must be finite with non-negative size, got [" << box.x << ", " << box.y
        << ", " << box.width << ", " << box.height << "]";
    throw Error(msg.str());
  }
  const double margin = std::hypot(box.width, box.height) / a;
  // Round outward so the margin is never smaller than the rule asks for.
  const double x0 = std::floor(box.x - margin);
  const double y0 = std::floor(box.y - margin);
  const double x1 = std::ceil(box.x + box.width + margin);
  const double y1 = std::ceil(box.y + box.height + margin);
  const double cx0 = std::max(0.0, x0);
  const double cy0 = std::max(0.0, y0);
  const double cx1 = std::min(static_cast<double>(frame_size.width), x1);
  const double cy1 = std::min(static_cast<double>(frame_size.height), y1);
  if (cx1 <= cx0 || cy1 <= cy0) return {};
  return {static_cast<int>(cx0), static_cast<int>(cy0), static_cast<int>(cx1 - cx0),
          static_cast<int>(cy1 - cy0)};
}

cv::Mat cropUser(const cv::Mat& frame, const cv::Rect2f& box, const cv::Size& output_size, double a) {
  if (output_size.width <= 0 || output_size.height <= 0) {
    throw Error("crop output size must be positive, got " + std::to_string(output_size.width) + "x" +
                std::to_string(output_size.height));
  }
  const cv::Rect region = cropRegion(box, frame.size(), a);
  if (region.empty()) throw Error("person box lies outside the frame; nothing to crop");
  cv::Mat resized;
  const bool shrinking = region.width > output_size.width && region.height > output_size.height;
  cv::resize(frame(region), resized, output_size, 0, 0, shrinking ? cv::INTER_AREA : cv::INTER_LINEAR);
  return resized;
}

}  // namespace urgr
