#include "urgr/perception/degradation.hpp"

#include <vector>

#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "urgr/common/error.hpp"

namespace urgr {

cv::Mat degrade(const cv::Mat& bgr, int jpeg_quality) {
  if (bgr.empty() || bgr.type() != CV_8UC3) throw Error("degrade: expects a non-empty BGR 8-bit image");
  if (jpeg_quality < 1 || jpeg_quality > 100) {
    throw Error("degrade: JPEG quality must be in 1..100, got " + std::to_string(jpeg_quality));
  }
  cv::Mat smooth, sharp;
  cv::GaussianBlur(bgr, smooth, cv::Size(5, 5), 0);
  const cv::Matx33f kernel(0, -1, 0, -1, 5, -1, 0, -1, 0);
  cv::filter2D(smooth, sharp, -1, kernel);
  std::vector<uchar> jpeg;
  cv::imencode(".jpg", sharp, jpeg, {cv::IMWRITE_JPEG_QUALITY, jpeg_quality});
  return cv::imdecode(jpeg, cv::IMREAD_COLOR);
}

}  // namespace urgr
