// What the recognizer reads from the user's pose (pose_estimator.hpp): which arm gestures, where its
// hand is, and the keypoints in the 18-point order of ROS4HRI's Skeleton2D for urgr/skeleton.
// Keypoint names are COCO's ("left_wrist" is the person's own left wrist).
#pragma once

#include <array>
#include <optional>
#include <string>
#include <vector>

#include <opencv2/core.hpp>

#include "urgr/perception/hand_stage.hpp"
#include "urgr/perception/pose_estimator.hpp"

namespace urgr {

/// Keypoints below this score are not read (MoveNet's scores drop as it fails: ~0.4 on 40 px people).
constexpr float kPoseMinScore = 0.3f;

/// The palm's centre: past the wrist along the forearm (image pixels).
cv::Point2f handPastWrist(const cv::Point2f& elbow, const cv::Point2f& wrist);

/// Where one arm's hand is, from its elbow and wrist alone (held low or raised: thumbs and beckoning
/// are often held below the elbow).
struct PoseHand {
  std::string side;  // the net's own label ("left" / "right")
  cv::Point2f hand;  // image pixels: past the wrist along the forearm, as GesturingArm::hand
  float score = 0;   // the lower of the elbow's and the wrist's scores
  double activity = -1;  // GesturingArm::activity where the shoulder is seen too, else -1 (unknown)
};

/// Each arm whose elbow and wrist score at least min_score (0, 1 or 2 hands).
std::vector<PoseHand> poseHands(const Pose& pose, float min_score = kPoseMinScore);

/// The pose's hands as a prior on the hand locator's heat map (hand_stage.hpp HandPrior): each of
/// poseHands() weighted by its score, times idle_weight unless its arm is raised or held out
/// (activity >= kGesturingActivity). The hanging hand weighs less: where the pose misses the
/// gesturing arm, a full-weight idle hand would draw the crop away from the gesture.
HandPrior handPriorFromPose(const Pose& pose, double gain, double sigma_over_box_height, double idle_weight,
                            float min_score = kPoseMinScore);

/// The arm that gestures and its hand, or nothing when neither arm is clearly raised or held out.
struct GesturingArm {
  std::string side;       // "left" or "right", the user's own (as GestureStamped.arm), read from the image
                          // (the user faces the camera: their left shoulder is the one on the image's right)
  cv::Point2f elbow;      // image pixels
  cv::Point2f wrist;
  cv::Point2f hand;       // the hand's centre, estimated along the forearm past the wrist
  float score = 0;        // the lowest keypoint score of that arm's shoulder, elbow and wrist
  double activity = 0;    // how far the wrist is from hanging: its rise above the hip and reach
                          // from the shoulder, over the torso length
};

/// A hanging arm reads ~0-0.2; a wrist at shoulder height or held out sideways reads ~0.6-1.
constexpr double kGesturingActivity = 0.35;

/// The more active arm when its keypoints score at least min_score and its activity reaches
/// kGesturingActivity; nothing otherwise (no pose, arms down, keypoints too weak).
std::optional<GesturingArm> gesturingArm(const Pose& pose, float min_score = kPoseMinScore);

/// How likely the person is making a gesture, from the pose alone, for user_policy gesturing: the more
/// active arm's activity (0 when no arm's shoulder, elbow and wrist reach min_score) mapped linearly
/// so that kGesturingActivity reads 0.5 and twice it 1 (clamped to [0, 1]). An arm raised from the
/// body reads above 0.5, hanging arms ~0-0.3.
double gesturingProbability(const Pose& pose, float min_score = kPoseMinScore);

/// The 18 ROS4HRI Skeleton2D points (NOSE, NECK, RIGHT_SHOULDER, ... RIGHT_EAR) from a COCO-named pose;
/// NECK is the shoulders' midpoint with the lower of their scores. A point the pose lacks has NaN
/// coordinates and score 0.
std::array<Keypoint, 18> skeleton18(const Pose& pose);

}  // namespace urgr
