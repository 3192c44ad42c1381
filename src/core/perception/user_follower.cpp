#include "urgr/perception/user_follower.hpp"

#include <algorithm>
#include <cmath>
#include <string>

#include "urgr/common/error.hpp"
#include "urgr/perception/pose_reading.hpp"

namespace urgr {

void UserFollowerOptions::validate() const {
  if (!(min_score >= 0.0f && min_score <= 1.0f)) throw Error("pose follow: min_score must be in [0, 1]");
  if (min_keypoints < 2 || min_keypoints > 64) throw Error("pose follow: min_keypoints must be in [2, 64]");
  if (!(max_scale_step >= 0.0 && max_scale_step <= 1.0)) throw Error("pose follow: max_scale_step must be in [0, 1]");
  if (!(max_shift > 0.0 && max_shift <= 10.0)) throw Error("pose follow: max_shift must be in (0, 10]");
}

bool isFollowedKeypoint(const std::string& name) {
  return name.find("elbow") == std::string::npos && name.find("wrist") == std::string::npos;
}

namespace {

// The margin around an arm's points, over the box height.
constexpr double kArmMargin = 0.04;

bool usable(const Keypoint& k, float min_score) {
  return k.score >= min_score && std::isfinite(k.point.x) && std::isfinite(k.point.y);
}

bool finiteBox(const cv::Rect2f& box) {
  return std::isfinite(box.x) && std::isfinite(box.y) && std::isfinite(box.width) && std::isfinite(box.height) &&
         box.width > 0 && box.height > 0;
}

}  // namespace

UserFollower::UserFollower(const UserFollowerOptions& options) : options_(options) { options_.validate(); }

void UserFollower::anchor(int user_id, const cv::Rect2f& box, const Pose& pose) {
  reset();
  if (user_id < 0 || !finiteBox(box)) return;
  std::vector<Reference> references;
  for (const Keypoint& k : pose.keypoints) {
    if (!isFollowedKeypoint(k.name) || !usable(k, options_.min_score)) continue;
    references.push_back({k.name, {(k.point.x - box.x) / box.height, (k.point.y - box.y) / box.height}});
  }
  if (static_cast<int>(references.size()) < options_.min_keypoints) return;
  user_id_ = user_id;
  anchor_box_ = box;
  last_box_ = box;
  last_body_ = box;
  references_ = std::move(references);
}

std::optional<cv::Rect2f> UserFollower::follow(int user_id, const Pose& pose) const {
  const auto followed = followBodyAndArms(user_id, pose);
  if (!followed) return std::nullopt;
  return followed->second;
}

std::optional<std::pair<cv::Rect2f, cv::Rect2f>> UserFollower::followBodyAndArms(int user_id, const Pose& pose) const {
  if (user_id < 0 || user_id != user_id_ || references_.empty()) return std::nullopt;
  // Least squares for the box's top-left t and height h with keypoint = t + h * reference.
  std::vector<std::pair<cv::Point2d, cv::Point2d>> pairs;  // (now, reference)
  for (const Reference& r : references_) {
    const Keypoint* k = pose.find(r.name);
    if (k && usable(*k, options_.min_score)) pairs.emplace_back(cv::Point2d(k->point), r.in_box);
  }
  if (static_cast<int>(pairs.size()) < options_.min_keypoints) return std::nullopt;
  cv::Point2d mean_now(0, 0), mean_ref(0, 0);
  for (const auto& [now, ref] : pairs) {
    mean_now += now;
    mean_ref += ref;
  }
  mean_now *= 1.0 / pairs.size();
  mean_ref *= 1.0 / pairs.size();
  double cross = 0, spread = 0;
  for (const auto& [now, ref] : pairs) {
    const cv::Point2d a = now - mean_now, b = ref - mean_ref;
    cross += a.dot(b);
    spread += b.dot(b);
  }
  if (!(spread > 1e-6)) return std::nullopt;  // the keypoints in one spot: no scale to read
  const double last_height = last_body_.height;
  const double height = std::clamp(cross / spread, last_height * (1.0 - options_.max_scale_step),
                                   last_height * (1.0 + options_.max_scale_step));
  const cv::Point2d top_left = mean_now - height * mean_ref;
  const double width = anchor_box_.width * height / anchor_box_.height;
  cv::Rect2f box(static_cast<float>(top_left.x), static_cast<float>(top_left.y), static_cast<float>(width),
                 static_cast<float>(height));
  if (!finiteBox(box)) return std::nullopt;
  const cv::Rect2f body = box;
  // A detector's box holds the arms too: one raised or held out since the search widens the box to
  // its elbow and hand (past the wrist), as the box the nets were trained on would.
  const double margin = kArmMargin * height;
  for (const char* side : {"left", "right"}) {
    const Keypoint* elbow = pose.find(std::string(side) + "_elbow");
    const Keypoint* wrist = pose.find(std::string(side) + "_wrist");
    if (!elbow || !wrist || !usable(*elbow, options_.min_score) || !usable(*wrist, options_.min_score)) continue;
    const cv::Point2f hand = handPastWrist(elbow->point, wrist->point);
    for (const cv::Point2f& p : {elbow->point, wrist->point, hand}) {
      const float left = std::min(box.x, static_cast<float>(p.x - margin));
      const float top = std::min(box.y, static_cast<float>(p.y - margin));
      const float right = std::max(box.x + box.width, static_cast<float>(p.x + margin));
      const float bottom = std::max(box.y + box.height, static_cast<float>(p.y + margin));
      box = cv::Rect2f(left, top, right - left, bottom - top);
    }
  }
  if (!finiteBox(box)) return std::nullopt;
  const cv::Point2d moved = (body.tl() + body.br()) * 0.5 - (last_body_.tl() + last_body_.br()) * 0.5;
  // A jump this large is the pose net on someone else (or on nothing), not the user walking.
  if (std::hypot(moved.x, moved.y) > options_.max_shift * last_height) return std::nullopt;
  return std::make_pair(body, box);
}

bool UserFollower::advance(int user_id, const Pose& pose) {
  const auto followed = followBodyAndArms(user_id, pose);
  if (!followed) return false;
  last_body_ = followed->first;
  last_box_ = followed->second;
  return true;
}

void followUser(const UserFollower& follower, FoundPeople& people) {
  if (people.user < 0 || people.user >= static_cast<int>(people.persons.size())) return;
  const auto box = follower.lastBox(people.user_id);
  if (!box) return;
  const cv::Rect2f whole(0, 0, static_cast<float>(people.frame.width), static_cast<float>(people.frame.height));
  const cv::Rect2f inside = *box & whole;  // boxes stay in the frame, as the detector's do
  if (inside.area() <= 0) return;
  people.persons[static_cast<std::size_t>(people.user)].box = inside;
  people.user_followed = true;
}

std::optional<cv::Rect2f> UserFollower::lastBox(int user_id) const {
  if (user_id < 0 || user_id != user_id_ || references_.empty()) return std::nullopt;
  return last_box_;
}

void UserFollower::reset() {
  user_id_ = -1;
  references_.clear();
}

}  // namespace urgr
