#include "urgr/perception/user_follower.hpp"

#include <algorithm>
#include <array>
#include <cmath>
#include <limits>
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

// Where no side of the anchor shows how far the outline reaches past the body keypoints: the share of
// the body height between the outermost shoulder or hip keypoint and the edge of a standing person's
// box, and between the highest face keypoint and the top of the head.
constexpr double kDefaultSideMargin = 0.06;
constexpr double kHeadAboveFace = 0.07;
// The most the search's box may differ from the body-and-arms model on its own frame, per edge, over
// the box height, for that difference to be carried to later frames.
constexpr double kMaxEdgeResidual = 0.05;

const char* const kArmSides[2] = {"left", "right"};

// One arm's elbow, wrist and the hand past it, where the pose sees elbow and wrist.
std::optional<std::array<cv::Point2f, 3>> armPoints(const Pose& pose, int arm, float min_score) {
  const Keypoint* elbow = pose.find(std::string(kArmSides[arm]) + "_elbow");
  const Keypoint* wrist = pose.find(std::string(kArmSides[arm]) + "_wrist");
  if (!elbow || !wrist || !usable(*elbow, min_score) || !usable(*wrist, min_score)) return std::nullopt;
  return std::array<cv::Point2f, 3>{elbow->point, wrist->point, handPastWrist(elbow->point, wrist->point)};
}

// The search's box with the arms that stick out of it taken out: a detector's box holds an arm held out
// or raised, and a box followed from it would stay that wide after the arm drops. Each side whose edge an
// arm's points explain is brought in to the body keypoints plus the outline margin read on the other
// side (where that arm hangs), the top to the face plus a head; `brought_in` records which edges (left,
// top, right, bottom; the bottom never) were. Sides that no arm explains stay where the detector put them.
cv::Rect2f bodyBoxOf(const cv::Rect2f& box, const Pose& pose, float min_score, std::array<bool, 4>& brought_in) {
  brought_in = {false, false, false, false};
  double left = std::numeric_limits<double>::infinity(), right = -left, top = left;
  int body_points = 0;
  for (const Keypoint& k : pose.keypoints) {
    if (!isFollowedKeypoint(k.name) || !usable(k, min_score)) continue;
    left = std::min(left, static_cast<double>(k.point.x));
    right = std::max(right, static_cast<double>(k.point.x));
    top = std::min(top, static_cast<double>(k.point.y));
    ++body_points;
  }
  if (body_points < 2) return box;
  const double bottom = box.y + box.height;
  const double body_height = (bottom - top) * (1.0 + kHeadAboveFace);
  if (!(body_height > 0)) return box;
  const double arm_margin = kArmMargin * body_height;
  const double default_margin = kDefaultSideMargin * body_height;
  const double head_top = top - kHeadAboveFace * (bottom - top);
  for (int arm = 0; arm < 2; ++arm) {
    const auto points = armPoints(pose, arm, min_score);
    if (!points) continue;
    for (const cv::Point2f& p : *points) {
      brought_in[0] = brought_in[0] || p.x - arm_margin < left - default_margin;
      brought_in[1] = brought_in[1] || p.y - arm_margin < head_top;
      brought_in[2] = brought_in[2] || p.x + arm_margin > right + default_margin;
    }
  }
  const double margin_left = left - box.x, margin_right = box.x + box.width - right;
  auto outline = [&](double other_side_margin, bool other_out) {
    return other_out ? default_margin : std::clamp(other_side_margin, 0.5 * default_margin, 2.0 * default_margin);
  };
  const double new_left = brought_in[0] ? std::max<double>(box.x, left - outline(margin_right, brought_in[2])) : box.x;
  const double new_right =
      brought_in[2] ? std::min<double>(box.x + box.width, right + outline(margin_left, brought_in[0])) : box.x + box.width;
  const double new_top = brought_in[1] ? std::max<double>(box.y, head_top) : box.y;
  if (!(new_right - new_left > 0) || !(bottom - new_top > 0)) {
    brought_in = {false, false, false, false};
    return box;
  }
  return cv::Rect2f(static_cast<float>(new_left), static_cast<float>(new_top), static_cast<float>(new_right - new_left),
                    static_cast<float>(bottom - new_top));
}

}  // namespace

UserFollower::UserFollower(const UserFollowerOptions& options) : options_(options) { options_.validate(); }

void UserFollower::anchor(int user_id, const cv::Rect2f& box, const Pose& pose) {
  reset();
  if (user_id < 0 || !finiteBox(box)) return;
  const cv::Rect2f body = bodyBoxOf(box, pose, options_.min_score, brought_in_);
  std::vector<Reference> references;
  for (const Keypoint& k : pose.keypoints) {
    if (!isFollowedKeypoint(k.name) || !usable(k, options_.min_score)) continue;
    references.push_back({k.name, {(k.point.x - body.x) / body.height, (k.point.y - body.y) / body.height}});
  }
  if (static_cast<int>(references.size()) < options_.min_keypoints) return;
  user_id_ = user_id;
  anchor_box_ = body;
  anchor_whole_ = box;
  last_box_ = box;
  last_body_ = body;
  references_ = std::move(references);
  // What the body-and-arms model of the box misses on the search's own frame (clothing, the outline
  // past a joint), per edge in units of the box height, is added back to every box followed from it.
  edge_residual_ = {0, 0, 0, 0};
  const auto model = followBodyAndArms(user_id, pose);
  if (model) {
    const cv::Rect2f& m = model->second;
    const double h = body.height, limit = kMaxEdgeResidual;
    edge_residual_ = {std::clamp((box.x - m.x) / h, -limit, limit), std::clamp((box.y - m.y) / h, -limit, limit),
                      std::clamp((box.br().x - m.br().x) / h, -limit, limit),
                      std::clamp((box.br().y - m.br().y) / h, -limit, limit)};
  }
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
  // The sides the anchor's body box was brought in on keep the search's edges unless the pose sees both
  // arms now: an arm it does not see may still be out, and the detector saw it. (Both arms, not the one
  // that stuck out: on a figure it takes for one seen from behind the net swaps its side labels from
  // frame to frame.)
  std::array<std::optional<std::array<cv::Point2f, 3>>, 2> arms;
  bool both_seen = true;
  for (int arm = 0; arm < 2; ++arm) {
    arms[arm] = armPoints(pose, arm, options_.min_score);
    both_seen = both_seen && arms[arm].has_value();
  }
  const double unit = height / anchor_box_.height;  // anchor pixels to pixels now
  // Per edge (left, top, right, bottom): whether it is the search's own, carried.
  std::array<bool, 4> searched_edge{};
  for (int edge = 0; edge < 4; ++edge) searched_edge[edge] = brought_in_[edge] && !both_seen;
  if (searched_edge[0]) {
    const float left = static_cast<float>(box.x + (anchor_whole_.x - anchor_box_.x) * unit);
    box.width += box.x - left;
    box.x = left;
  }
  if (searched_edge[2]) {
    box.width = static_cast<float>(box.width + (anchor_whole_.br().x - anchor_box_.br().x) * unit);
  }
  if (searched_edge[1]) {
    const float top = static_cast<float>(box.y + (anchor_whole_.y - anchor_box_.y) * unit);
    box.height += box.y - top;
    box.y = top;
  }
  // A detector's box holds the arms too: one raised or held out since the search widens the box to
  // its elbow and hand (past the wrist), as the box the nets were trained on would.
  const double margin = kArmMargin * height;
  for (const auto& points : arms) {
    if (!points) continue;
    for (const cv::Point2f& p : *points) {
      const float left = std::min(box.x, static_cast<float>(p.x - margin));
      const float top = std::min(box.y, static_cast<float>(p.y - margin));
      const float right = std::max(box.x + box.width, static_cast<float>(p.x + margin));
      const float bottom = std::max(box.y + box.height, static_cast<float>(p.y + margin));
      box = cv::Rect2f(left, top, right - left, bottom - top);
    }
  }
  {
    auto residual = [&](int edge) { return searched_edge[edge] ? 0.0 : edge_residual_[edge] * height; };
    const double left = box.x + residual(0), top = box.y + residual(1);
    const double right = box.br().x + residual(2), bottom = box.br().y + residual(3);
    box = cv::Rect2f(static_cast<float>(left), static_cast<float>(top), static_cast<float>(right - left),
                     static_cast<float>(bottom - top));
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
