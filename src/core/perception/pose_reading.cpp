#include "urgr/perception/pose_reading.hpp"

#include <algorithm>
#include <cmath>
#include <limits>

namespace urgr {
namespace {

// Past the wrist along the forearm: the palm's centre is ~8 cm beyond a ~26 cm forearm's wrist.
constexpr double kHandBeyondWrist = 0.3;

const Keypoint* confident(const Pose& pose, const std::string& name, float min_score) {
  const Keypoint* k = pose.find(name);
  return k && k->score >= min_score && std::isfinite(k->point.x) && std::isfinite(k->point.y) ? k : nullptr;
}

/// One arm, with the net's own side label, when its shoulder, elbow and wrist reach min_score.
std::optional<GesturingArm> armReading(const Pose& pose, const std::string& side, float min_score) {
  const Keypoint* shoulder = confident(pose, side + "_shoulder", min_score);
  const Keypoint* elbow = confident(pose, side + "_elbow", min_score);
  const Keypoint* wrist = confident(pose, side + "_wrist", min_score);
  if (!shoulder || !elbow || !wrist) return std::nullopt;
  // The torso length scales the reading to the person's size in the image: from the shoulder to the
  // hip of the same side, or (hip not seen) twice the upper arm.
  const Keypoint* hip = confident(pose, side + "_hip", min_score);
  const double upper_arm = cv::norm(elbow->point - shoulder->point);
  const double torso = hip ? std::max(cv::norm(hip->point - shoulder->point), upper_arm) : 2.0 * upper_arm;
  if (!(torso > 1e-3)) return std::nullopt;
  const double hip_row = hip ? hip->point.y : shoulder->point.y + torso;
  const double rise = std::max(0.0, (hip_row - wrist->point.y) / torso);          // 0 hanging, 1 at the shoulder
  const double reach = std::abs(wrist->point.x - shoulder->point.x) / torso;     // sideways or toward the camera
  const double activity = std::max(rise, reach);
  GesturingArm arm;
  arm.side = side;
  arm.elbow = elbow->point;
  arm.wrist = wrist->point;
  arm.hand = handPastWrist(elbow->point, wrist->point);
  arm.score = std::min({shoulder->score, elbow->score, wrist->score});
  arm.activity = activity;
  return arm;
}

/// The more active of the two arms whose shoulder, elbow and wrist reach min_score, with the net's own
/// side label; nothing when neither arm is seen.
std::optional<GesturingArm> mostActiveArm(const Pose& pose, float min_score) {
  std::optional<GesturingArm> best;
  for (const std::string side : {"left", "right"}) {
    const auto arm = armReading(pose, side, min_score);
    if (arm && (!best || arm->activity > best->activity)) best = arm;
  }
  return best;
}

}  // namespace

cv::Point2f handPastWrist(const cv::Point2f& elbow, const cv::Point2f& wrist) {
  return wrist + static_cast<float>(kHandBeyondWrist) * (wrist - elbow);
}

std::vector<PoseHand> poseHands(const Pose& pose, float min_score) {
  std::vector<PoseHand> hands;
  for (const std::string side : {"left", "right"}) {
    const Keypoint* elbow = confident(pose, side + "_elbow", min_score);
    const Keypoint* wrist = confident(pose, side + "_wrist", min_score);
    if (elbow && wrist) hands.push_back({side, handPastWrist(elbow->point, wrist->point), std::min(elbow->score, wrist->score)});
  }
  for (PoseHand& hand : hands) {
    if (const auto arm = armReading(pose, hand.side, min_score)) hand.activity = arm->activity;
  }
  return hands;
}

HandPrior handPriorFromPose(const Pose& pose, double gain, double sigma_over_box_height, double idle_weight,
                            float min_score) {
  HandPrior prior;
  prior.gain = gain;
  prior.sigma_over_box_height = sigma_over_box_height;
  for (const PoseHand& hand : poseHands(pose, min_score)) {
    prior.hands.push_back(hand.hand);
    prior.weights.push_back(static_cast<float>(hand.score * (hand.activity >= kGesturingActivity ? 1.0 : idle_weight)));
  }
  return prior;
}

double gesturingProbability(const Pose& pose, float min_score) {
  const std::optional<GesturingArm> arm = mostActiveArm(pose, min_score);
  return arm ? std::clamp(arm->activity / (2.0 * kGesturingActivity), 0.0, 1.0) : 0.0;
}

std::optional<GesturingArm> gesturingArm(const Pose& pose, float min_score) {
  std::optional<GesturingArm> best = mostActiveArm(pose, min_score);
  if (!best || best->activity < kGesturingActivity) return std::nullopt;
  // Which of the user's arms it is, from where it is in the image rather than from the net's own
  // left/right: the user faces the camera (as behavior.hpp assumes), so their left side is on the
  // image's right. A net that takes a faceless or back-lit person for one seen from behind swaps its
  // labels (on the renders, 22 % of the arms it found at 2-5 m), while the geometry does not.
  const std::string other = best->side == "left" ? "right" : "left";
  const Keypoint* own_shoulder = confident(pose, best->side + "_shoulder", min_score);
  const Keypoint* other_shoulder = confident(pose, other + "_shoulder", min_score);
  if (own_shoulder && other_shoulder && std::abs(own_shoulder->point.x - other_shoulder->point.x) > 1e-3f) {
    best->side = own_shoulder->point.x > other_shoulder->point.x ? "left" : "right";
  }
  return best;
}

std::array<Keypoint, 18> skeleton18(const Pose& pose) {
  static const char* const kNames[18] = {"nose", "neck", "right_shoulder", "right_elbow", "right_wrist",
                                         "left_shoulder", "left_elbow", "left_wrist", "right_hip", "right_knee",
                                         "right_ankle", "left_hip", "left_knee", "left_ankle", "left_eye",
                                         "right_eye", "left_ear", "right_ear"};
  const float nan = std::numeric_limits<float>::quiet_NaN();
  std::array<Keypoint, 18> out;
  for (std::size_t i = 0; i < out.size(); ++i) {
    out[i].name = kNames[i];
    out[i].point = {nan, nan};
    out[i].score = 0;
    if (const Keypoint* k = pose.find(kNames[i])) {
      out[i].point = k->point;
      out[i].score = k->score;
    }
  }
  const Keypoint* left = pose.find("left_shoulder");
  const Keypoint* right = pose.find("right_shoulder");
  if (left && right) {
    out[1].point = 0.5f * (left->point + right->point);
    out[1].score = std::min(left->score, right->score);
  }
  return out;
}

}  // namespace urgr
