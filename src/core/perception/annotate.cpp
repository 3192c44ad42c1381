#include "urgr/perception/annotate.hpp"

#include <cmath>
#include <cstdio>

#include <opencv2/imgproc.hpp>

namespace urgr {
namespace {

void label(cv::Mat& image, const std::string& text, cv::Point origin, const cv::Scalar& color) {
  const int font = cv::FONT_HERSHEY_SIMPLEX;
  const double scale = 0.5;
  int baseline = 0;
  const cv::Size size = cv::getTextSize(text, font, scale, 1, &baseline);
  origin.x = std::clamp(origin.x, 0, std::max(0, image.cols - size.width));
  origin.y = std::clamp(origin.y, size.height + 2, std::max(size.height + 2, image.rows - baseline));
  cv::rectangle(image, {origin.x, origin.y - size.height - 2}, {origin.x + size.width, origin.y + baseline},
                cv::Scalar(0, 0, 0), cv::FILLED);
  cv::putText(image, text, origin, font, scale, color, 1, cv::LINE_AA);
}

}  // namespace

void drawSkeleton(cv::Mat& bgr, const Pose& pose, const std::string& gesturing_arm) {
  // COCO limbs by name, so any net with COCO keypoint names draws; weak keypoints are left out.
  static const std::pair<const char*, const char*> kLimbs[] = {
      {"left_shoulder", "right_shoulder"}, {"left_hip", "right_hip"},       {"left_shoulder", "left_hip"},
      {"right_shoulder", "right_hip"},     {"left_shoulder", "left_elbow"}, {"left_elbow", "left_wrist"},
      {"right_shoulder", "right_elbow"},   {"right_elbow", "right_wrist"},  {"left_hip", "left_knee"},
      {"left_knee", "left_ankle"},         {"right_hip", "right_knee"},     {"right_knee", "right_ankle"},
      {"nose", "left_eye"},                {"nose", "right_eye"},           {"left_eye", "left_ear"},
      {"right_eye", "right_ear"}};
  const auto usable = [](const Keypoint* k) {
    return k && k->score >= kPoseMinScore && std::isfinite(k->point.x) && std::isfinite(k->point.y);
  };
  for (const auto& [a, b] : kLimbs) {
    const Keypoint* ka = pose.find(a);
    const Keypoint* kb = pose.find(b);
    if (!usable(ka) || !usable(kb)) continue;
    // The gesturing arm stands out: the arm its gesture was read on.
    const bool gesturing = !gesturing_arm.empty() && std::string(a).rfind(gesturing_arm + "_", 0) == 0 &&
                           std::string(b).rfind(gesturing_arm + "_", 0) == 0;
    cv::line(bgr, ka->point, kb->point, gesturing ? kHandBoxColor : kSkeletonColor, gesturing ? 2 : 1, cv::LINE_AA);
  }
  for (const Keypoint& k : pose.keypoints) {
    if (usable(&k)) cv::circle(bgr, k.point, 2, kSkeletonColor, cv::FILLED, cv::LINE_AA);
  }
}

void drawHandLandmarks(cv::Mat& bgr, const HandLandmarks& hand) {
  if (hand.empty() || hand.presence < kHandLandmarksMinPresence) return;
  // MediaPipe's hand: each finger a chain from the wrist to its tip, by landmark name.
  static const std::vector<std::vector<const char*>> kFingers = {
      {"wrist", "thumb_cmc", "thumb_mcp", "thumb_ip", "thumb_tip"},
      {"wrist", "index_finger_mcp", "index_finger_pip", "index_finger_dip", "index_finger_tip"},
      {"wrist", "middle_finger_mcp", "middle_finger_pip", "middle_finger_dip", "middle_finger_tip"},
      {"wrist", "ring_finger_mcp", "ring_finger_pip", "ring_finger_dip", "ring_finger_tip"},
      {"wrist", "pinky_mcp", "pinky_pip", "pinky_dip", "pinky_tip"}};
  for (const auto& finger : kFingers) {
    for (std::size_t i = 1; i < finger.size(); ++i) {
      const Keypoint* a = hand.find(finger[i - 1]);
      const Keypoint* b = hand.find(finger[i]);
      if (a && b) cv::line(bgr, a->point, b->point, kHandBoxColor, 1, cv::LINE_AA);
    }
  }
}

void drawRecognition(cv::Mat& bgr, const Recognition& recognition, double fps) {
  for (std::size_t i = 0; i < recognition.persons.size(); ++i) {
    if (static_cast<int>(i) == recognition.user) continue;
    cv::rectangle(bgr, recognition.persons[i].box, kOtherBoxColor, 1);
  }
  char text[160];
  if (recognition.user_found()) {
    const auto& user = recognition.persons[static_cast<std::size_t>(recognition.user)];
    cv::rectangle(bgr, user.box, kUserBoxColor, 2);
    if (recognition.hand_located) cv::rectangle(bgr, recognition.hand_region, kHandBoxColor, 1);
    drawSkeleton(bgr, recognition.pose, recognition.arm);
    drawHandLandmarks(bgr, recognition.hand_landmarks);
    const char* gesture = recognition.classified ? gestureName(recognition.scores.gesture).data() : "no classifier";
    std::snprintf(text, sizeof text, "%s %.0f%%", gesture, 100.0 * recognition.scores.confidence);
    label(bgr, text, {static_cast<int>(user.box.x), static_cast<int>(user.box.y) - 4}, kUserBoxColor);
    // The identity shows handovers between people (user_policy gesturing) and lost-and-found users.
    if (std::isfinite(recognition.position.range_m)) {
      // "<": the box is cut by the frame's top or bottom edge, the user is nearer than the estimate.
      std::snprintf(text, sizeof text, "#%d %s%.1f m%s", recognition.user_id,
                    recognition.position.range_is_upper_bound ? "<" : "", recognition.position.range_m,
                    recognition.enhanced ? " HQ" : "");
    } else {
      std::snprintf(text, sizeof text, "#%d ? m%s", recognition.user_id, recognition.enhanced ? " HQ" : "");
    }
    label(bgr, text, {static_cast<int>(user.box.x), static_cast<int>(user.box.br().y) + 16}, kUserBoxColor);
  }
  std::snprintf(text, sizeof text, "persons %zu", recognition.persons.size());
  if (fps > 0) std::snprintf(text, sizeof text, "persons %zu  %.1f Hz", recognition.persons.size(), fps);
  // Bottom left: the user's labels sit above and below the box, often near the top of the frame.
  label(bgr, text, {4, bgr.rows - 6}, cv::Scalar(255, 255, 255));
}

}  // namespace urgr
