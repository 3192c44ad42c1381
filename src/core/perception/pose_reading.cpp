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

/// The more active of the two arms whose shoulder, elbow and wrist reach min_score, with the net's own
/// side label; nothing when neither arm is seen.
std::optional<GesturingArm> mostActiveArm(const Pose& pose, float min_score) {
  std::optional<GesturingArm> best;
  for (const std::string side : {"left", "right"}) {
    const Keypoint* shoulder = confident(pose, side + "_shoulder", min_score);
    const Keypoint* elbow = confident(pose, side + "_elbow", min_score);
    const Keypoint* wrist = confident(pose, side + "_wrist", min_score);
    if (!shoulder || !elbow || !wrist) continue;
    // The torso length scales the reading to the person's size in the image: from the shoulder to the
    // hip of the same side, or (hip not seen) twice the upper arm.
    const Keypoint* hip = confident(pose, side + "_hip", min_score);
    const double upper_arm = cv::norm(elbow->point - shoulder->point);
    const double torso = hip ? std::max(cv::norm(hip->point - shoulder->point), upper_arm) : 2.0 * upper_arm;
    if (!(torso > 1e-3)) continue;
    const double hip_row = hip ? hip->point.y : shoulder->point.y + torso;
    const double rise = std::max(0.0, (hip_row - wrist->point.y) / torso);          // 0 hanging, 1 at the shoulder
    const double reach = std::abs(wrist->point.x - shoulder->point.x) / torso;     // sideways or toward the camera
    const double activity = std::max(rise, reach);
    GesturingArm arm;
    arm.side = side;
    arm.elbow = elbow->point;
    arm.wrist = wrist->point;
    arm.hand = wrist->point + static_cast<float>(kHandBeyondWrist) * (wrist->point - elbow->point);
    arm.score = std::min({shoulder->score, elbow->score, wrist->score});
    arm.activity = activity;
    if (!best || activity > best->activity) best = arm;
  }
  return best;
}

}  // namespace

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
