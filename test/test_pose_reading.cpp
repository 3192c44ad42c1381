// What the recognizer reads from a pose (pose_reading.hpp), on hand-made COCO poses of a person
// 200 px tall facing the camera (their left arm on the image's right).
#include <cmath>
#include <map>

#include <gtest/gtest.h>

#include "urgr/perception/pose_reading.hpp"

namespace urgr {
namespace {

// Standing, arms hanging: shoulders at y 60, hips at y 130, wrists at y 135.
std::map<std::string, cv::Point2f> standing() {
  return {{"nose", {100, 30}},          {"left_eye", {105, 26}},       {"right_eye", {95, 26}},
          {"left_ear", {110, 28}},      {"right_ear", {90, 28}},       {"left_shoulder", {120, 60}},
          {"right_shoulder", {80, 60}}, {"left_elbow", {124, 98}},     {"right_elbow", {76, 98}},
          {"left_wrist", {126, 135}},   {"right_wrist", {74, 135}},    {"left_hip", {112, 130}},
          {"right_hip", {88, 130}},     {"left_knee", {112, 170}},     {"right_knee", {88, 170}},
          {"left_ankle", {112, 205}},   {"right_ankle", {88, 205}}};
}

Pose poseOf(const std::map<std::string, cv::Point2f>& points, float score = 0.8f) {
  Pose pose;
  for (const auto& [name, point] : points) pose.keypoints.push_back({name, point, score});
  return pose;
}

TEST(PoseReading, ArmsDownIsNoGesturingArm) {
  EXPECT_FALSE(gesturingArm(poseOf(standing())).has_value());
  EXPECT_FALSE(gesturingArm(Pose{}).has_value());
}

TEST(PoseReading, ARaisedOrHeldOutArmIsTheGesturingOne) {
  auto raised = standing();  // the user's right hand up beside the head (a stop, a wave)
  raised["right_elbow"] = {70, 40};
  raised["right_wrist"] = {72, 10};
  const auto arm = gesturingArm(poseOf(raised));
  ASSERT_TRUE(arm.has_value());
  EXPECT_EQ(arm->side, "right");
  EXPECT_GT(arm->activity, 1.0);
  // The hand lies past the wrist along the forearm (up here).
  EXPECT_LT(arm->hand.y, arm->wrist.y);

  auto pointing = standing();  // the user's left arm held out sideways (pointing)
  pointing["left_elbow"] = {150, 62};
  pointing["left_wrist"] = {180, 64};
  const auto point = gesturingArm(poseOf(pointing));
  ASSERT_TRUE(point.has_value());
  EXPECT_EQ(point->side, "left");
  EXPECT_GT(point->hand.x, point->wrist.x);
}

// user_policy gesturing's guess from the pose: hanging arms read below 0.5, a raised or held-out arm
// above it, no arm seen 0.
TEST(PoseReading, GesturingProbabilityIsHighOnlyForARaisedArm) {
  EXPECT_LT(gesturingProbability(poseOf(standing())), 0.5);
  EXPECT_EQ(gesturingProbability(Pose{}), 0.0);
  EXPECT_EQ(gesturingProbability(poseOf(standing(), 0.1f)), 0.0) << "keypoints too weak to read";
  auto raised = standing();
  raised["right_elbow"] = {70, 40};
  raised["right_wrist"] = {72, 10};
  EXPECT_EQ(gesturingProbability(poseOf(raised)), 1.0);
  auto pointing = standing();
  pointing["left_elbow"] = {150, 62};
  pointing["left_wrist"] = {180, 64};
  EXPECT_GT(gesturingProbability(poseOf(pointing)), 0.5);
  auto half = standing();  // the forearm lifted to the front, hand at the waist: in between
  half["left_wrist"] = {128, 110};
  const double p = gesturingProbability(poseOf(half));
  EXPECT_GT(p, gesturingProbability(poseOf(standing())));
  EXPECT_LT(p, gesturingProbability(poseOf(pointing)));
}

// A net that takes the user for someone seen from behind names their arms the other way round; the
// arm's side comes from the image (the user faces the camera), so it stays the user's own.
TEST(PoseReading, TheArmsSideComesFromTheImageNotTheNetsLabels) {
  auto pointing = standing();
  pointing["left_elbow"] = {150, 62};
  pointing["left_wrist"] = {180, 64};
  std::map<std::string, cv::Point2f> swapped;
  for (const auto& [name, point] : pointing) {
    std::string other = name;
    if (name.rfind("left_", 0) == 0) other = "right_" + name.substr(5);
    if (name.rfind("right_", 0) == 0) other = "left_" + name.substr(6);
    swapped[other] = point;
  }
  const auto arm = gesturingArm(poseOf(swapped));
  ASSERT_TRUE(arm.has_value());
  EXPECT_EQ(arm->side, "left") << "the held-out arm is on the image's right: the user's left";
}

TEST(PoseReading, WeakKeypointsAreNotRead) {
  auto raised = standing();
  raised["right_wrist"] = {72, 10};
  Pose pose = poseOf(raised);
  for (auto& k : pose.keypoints) {
    if (k.name == "right_wrist") k.score = 0.1f;
  }
  EXPECT_FALSE(gesturingArm(pose).has_value());
  for (auto& k : pose.keypoints) {
    if (k.name == "right_wrist") k.point.x = std::nanf("");
  }
  EXPECT_FALSE(gesturingArm(pose, 0.0f).has_value()) << "a NaN keypoint is never read";
}

TEST(PoseReading, Skeleton18IsTheRos4HriOrderWithTheNeckBetweenTheShoulders) {
  const auto points = skeleton18(poseOf(standing()));
  EXPECT_EQ(points[0].name, "nose");
  EXPECT_EQ(points[1].name, "neck");
  EXPECT_FLOAT_EQ(points[1].point.x, 100.0f);
  EXPECT_FLOAT_EQ(points[1].point.y, 60.0f);
  EXPECT_EQ(points[4].name, "right_wrist");
  EXPECT_FLOAT_EQ(points[4].point.x, 74.0f);
  EXPECT_EQ(points[7].name, "left_wrist");
  EXPECT_EQ(points[14].name, "left_eye");
  EXPECT_EQ(points[17].name, "right_ear");
  const auto empty = skeleton18(Pose{});
  EXPECT_TRUE(std::isnan(empty[4].point.x));
  EXPECT_EQ(empty[4].score, 0.0f);
}

}  // namespace
}  // namespace urgr
