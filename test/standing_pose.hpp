// A standing person's 17 COCO keypoints at fixed places in a box, for tests that follow a user by
// their pose without a pose net.
#pragma once

#include <opencv2/core.hpp>

#include "urgr/perception/pose_estimator.hpp"

namespace urgr_test {

inline urgr::Pose standingPose(const cv::Rect2f& box, float score = 0.9f) {
  static const char* const kNames[17] = {"nose",          "left_eye",       "right_eye",  "left_ear",
                                         "right_ear",     "left_shoulder",  "right_shoulder", "left_elbow",
                                         "right_elbow",   "left_wrist",     "right_wrist", "left_hip",
                                         "right_hip",     "left_knee",      "right_knee", "left_ankle",
                                         "right_ankle"};
  static const float kPlaces[17][2] = {{0.5f, 0.08f},  {0.45f, 0.06f}, {0.55f, 0.06f}, {0.4f, 0.07f},
                                       {0.6f, 0.07f},  {0.3f, 0.2f},   {0.7f, 0.2f},   {0.25f, 0.35f},
                                       {0.75f, 0.35f}, {0.25f, 0.5f},  {0.75f, 0.5f},  {0.35f, 0.52f},
                                       {0.65f, 0.52f}, {0.35f, 0.72f}, {0.65f, 0.72f}, {0.35f, 0.95f},
                                       {0.65f, 0.95f}};
  urgr::Pose pose;
  for (int i = 0; i < 17; ++i) {
    pose.keypoints.push_back(
        {kNames[i], {box.x + kPlaces[i][0] * box.width, box.y + kPlaces[i][1] * box.height}, score});
  }
  return pose;
}

}  // namespace urgr_test
