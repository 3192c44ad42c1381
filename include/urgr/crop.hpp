// The paper's crop rule (section 3.3.1): the person box is extended by b/a pixels on every side,
// b being the box diagonal and a the user-to-image ratio (6.5), so that the gesturing arm, which the
// detector's box often cuts, stays in the crop whatever the gesture's width.
#pragma once

#include <opencv2/core.hpp>

namespace urgr {

inline constexpr double kDefaultCropRatio = 6.5;

/// The crop region for `box` in a frame of `frame_size`: `box` grown by diag/a on each side, rounded
/// outward to whole pixels and clamped to the frame. Empty when the box misses the frame entirely.
/// Throws urgr::Error when a <= 0 or the box has a non-finite or negative size.
cv::Rect cropRegion(const cv::Rect2f& box, const cv::Size& frame_size, double a = kDefaultCropRatio);

/// cropRegion() cut out of `frame` and stretched to `output_size` (bilinear, or area when shrinking).
/// Throws urgr::Error when the region is empty.
cv::Mat cropUser(const cv::Mat& frame, const cv::Rect2f& box, const cv::Size& output_size,
                 double a = kDefaultCropRatio);

}  // namespace urgr
