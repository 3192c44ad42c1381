// The overlay users watch in rviz (urgr/image_annotated) and urgr_image --annotate writes.
#pragma once

#include <string>

#include <opencv2/core.hpp>

#include "urgr/perception/pose_reading.hpp"
#include "urgr/perception/recognizer.hpp"

namespace urgr {

/// Colour of the user's box (BGR); other people are drawn grey. Exposed so tests can look for it.
inline const cv::Scalar kUserBoxColor(0, 220, 0);
inline const cv::Scalar kOtherBoxColor(140, 140, 140);
/// Colour of the hand square the hand stage classified (BGR).
inline const cv::Scalar kHandBoxColor(255, 190, 0);
/// Colour of the body skeleton (BGR); the gesturing arm is drawn thicker in kHandBoxColor.
inline const cv::Scalar kSkeletonColor(0, 200, 255);

/// The pose's COCO limbs and keypoints (those scoring at least kPoseMinScore), the gesturing arm
/// ("left", "right" or "") highlighted.
void drawSkeleton(cv::Mat& bgr, const Pose& pose, const std::string& gesturing_arm);

/// Hand landmarks are drawn when the net is at least this sure its crop holds a hand.
constexpr float kHandLandmarksMinPresence = 0.5f;

/// The hand's five fingers, wrist to tip, in kHandBoxColor (nothing below kHandLandmarksMinPresence).
void drawHandLandmarks(cv::Mat& bgr, const HandLandmarks& hand);

/// Draws every person (user in kUserBoxColor, others grey), the hand square when the hand stage ran
/// (kHandBoxColor), the user's skeleton when a pose net ran, the gesture name and confidence, the estimated distance, whether HQ-Net ran, and
/// `fps` when positive, onto `bgr` in place.
void drawRecognition(cv::Mat& bgr, const Recognition& recognition, double fps);

}  // namespace urgr
