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

// The hand crop rule of the hand stage (training/urgr_train/crop.py hand_rect / crop_hand is the
// reference; test/fixtures/nets/hand_crop_cases.json holds its results): a square of the full-resolution
// frame around the located hand, its side a fixed fraction of the person box height, so the hand fills
// the same share of the hand classifier's input at every distance.

/// The square [x, x+side) x [y, y+side) in frame pixels: side = max(1, floor(k * box_height + 0.5)),
/// x = floor(cx - side/2 + 0.5), y likewise. It may reach past the frame. Throws urgr::Error on a
/// non-finite centre or a box height or k that is not positive.
cv::Rect handRegion(const cv::Point2d& centre, double box_height, double side_over_box_height);

/// `rect` of the frame, the part beyond the frame's edge filled by repeating its edge pixels, resized
/// to size x size as cropUser() resizes. `image` is the frame, or a part of it whose top-left corner
/// sits at `origin` in a frame of `frame_size` (empty = image.size()); it must hold every in-frame
/// pixel of `rect`. Throws urgr::Error when `rect` misses the frame or leaves `image`, or size <= 0.
cv::Mat cropHand(const cv::Mat& image, const cv::Rect& rect, int size, const cv::Point& origin = {0, 0},
                 const cv::Size& frame_size = {});

}  // namespace urgr
