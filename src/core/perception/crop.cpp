#include "urgr/perception/crop.hpp"

#include <cmath>
#include <sstream>

#include <opencv2/imgproc.hpp>

#include "urgr/common/error.hpp"

namespace urgr {
namespace {

/// Stretch to `size`: area averaging when shrinking in both directions, else bilinear (the rule the
/// training side's crop.resize "runtime" follows). A crop already at `size` is returned as it is.
cv::Mat resizeForNet(const cv::Mat& image, const cv::Size& size) {
  if (image.size() == size) return image.clone();
  cv::Mat resized;
  const bool shrinking = image.cols > size.width && image.rows > size.height;
  cv::resize(image, resized, size, 0, 0, shrinking ? cv::INTER_AREA : cv::INTER_LINEAR);
  return resized;
}

}  // namespace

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
  return resizeForNet(frame(region), output_size);
}

cv::Rect handRegion(const cv::Point2d& centre, double box_height, double side_over_box_height) {
  if (!std::isfinite(centre.x) || !std::isfinite(centre.y) || !(box_height > 0.0) || !std::isfinite(box_height) ||
      !(side_over_box_height > 0.0) || !std::isfinite(side_over_box_height)) {
    std::ostringstream msg;
    msg << "hand crop rule: needs a finite centre, box height > 0 and side_over_box_height > 0, got centre ("
        << centre.x << ", " << centre.y << "), box height " << box_height << ", side_over_box_height "
        << side_over_box_height;
    throw Error(msg.str());
  }
  // floor(v + 0.5) rounds halves up for every value, as the Python rule's round_half_up (not std::round).
  const double side = std::max(1.0, std::floor(side_over_box_height * box_height + 0.5));
  // Beyond these the integer rectangle would overflow; no camera frame comes near them.
  if (side > 1e6 || std::abs(centre.x) > 1e7 || std::abs(centre.y) > 1e7) {
    std::ostringstream msg;
    msg << "hand crop rule: centre (" << centre.x << ", " << centre.y << ") or side " << side << " px out of range";
    throw Error(msg.str());
  }
  const int x = static_cast<int>(std::floor(centre.x - side / 2 + 0.5));
  const int y = static_cast<int>(std::floor(centre.y - side / 2 + 0.5));
  return {x, y, static_cast<int>(side), static_cast<int>(side)};
}

cv::Mat cropHand(const cv::Mat& image, const cv::Rect& rect, int size, const cv::Point& origin,
                 const cv::Size& frame_size) {
  if (size <= 0) throw Error("hand crop size must be positive, got " + std::to_string(size));
  if (image.empty()) throw Error("hand crop rule: empty image");
  const cv::Size frame = frame_size.empty() ? image.size() : frame_size;
  const cv::Rect inside = rect & cv::Rect(cv::Point(0, 0), frame);
  std::ostringstream where;
  where << "[" << rect.x << ", " << rect.y << ", " << rect.width << ", " << rect.height << "]";
  if (inside.empty()) {
    throw Error("hand crop rule: " + where.str() + " lies outside the " + std::to_string(frame.width) + "x" +
                std::to_string(frame.height) + " frame");
  }
  const cv::Rect in_image = inside - origin;
  if ((in_image & cv::Rect(cv::Point(0, 0), image.size())) != in_image) {
    throw Error("hand crop rule: " + where.str() + " leaves the " + std::to_string(image.cols) + "x" +
                std::to_string(image.rows) + " part of the frame at (" + std::to_string(origin.x) + ", " +
                std::to_string(origin.y) + ")");
  }
  cv::Mat padded;
  cv::copyMakeBorder(image(in_image), padded, inside.y - rect.y, rect.br().y - inside.br().y, inside.x - rect.x,
                     rect.br().x - inside.br().x, cv::BORDER_REPLICATE);
  return resizeForNet(padded, cv::Size(size, size));
}

}  // namespace urgr
