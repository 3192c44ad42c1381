// The overlay users watch in rviz (urgr/image_annotated) and urgr_image --annotate writes.
#pragma once

#include <opencv2/core.hpp>

#include "urgr/recognizer.hpp"

namespace urgr {

/// Colour of the user's box (BGR); other people are drawn grey. Exposed so tests can look for it.
inline const cv::Scalar kUserBoxColor(0, 220, 0);
inline const cv::Scalar kOtherBoxColor(140, 140, 140);
/// Colour of the hand square the hand stage classified (BGR).
inline const cv::Scalar kHandBoxColor(255, 190, 0);

/// Draws every person (user in kUserBoxColor, others grey), the hand square when the hand stage ran
/// (kHandBoxColor), the gesture name and confidence, the estimated distance, whether HQ-Net ran, and
/// `fps` when positive, onto `bgr` in place.
void drawRecognition(cv::Mat& bgr, const Recognition& recognition, double fps);

}  // namespace urgr
