// Following the user between person searches by the body pose. The pose net runs on the user every
// frame anyway (~15 ms, against ~52 ms for a search of the frame); its head, torso and leg keypoints
// keep their place in the person's box while the arms gesture, so the box of the last search can be
// carried to where those keypoints are now (a shift and a scale, fitted by least squares). The search
// can then run less often, or off the frame's path (the asynchronous search), without cropping the
// user where they stood a few frames ago.
#pragma once

#include <array>
#include <optional>
#include <utility>
#include <string>
#include <vector>

#include <opencv2/core.hpp>

#include "urgr/perception/person_finder.hpp"
#include "urgr/perception/pose_estimator.hpp"

namespace urgr {

struct UserFollowerOptions {
  float min_score = 0.3f;      // keypoints below this score are not used
  int min_keypoints = 4;       // fewer usable keypoints in common with the anchor: no follow
  double max_scale_step = 0.15;  // the box's scale changes by at most this share per follow()
  double max_shift = 0.5;      // ... and moves by at most this share of its height

  /// Throws urgr::Error naming the first invalid field.
  void validate() const;
};

class UserFollower {
 public:
  explicit UserFollower(const UserFollowerOptions& options = {});

  /// A search found the user `user_id` in `box` on a frame whose pose (frame pixels) is `pose`: the
  /// keypoints' places within the box become the reference. A pose with too few usable keypoints
  /// leaves the follower without an anchor (follow() gives nothing until the next anchor).
  void anchor(int user_id, const cv::Rect2f& box, const Pose& pose);

  /// The user's box on a later frame whose pose is `pose`: the anchor box moved and scaled so that its
  /// reference keypoints land where `pose` has them (the scale changed by at most max_scale_step and
  /// the centre by at most max_shift x the height from the last step), then widened to hold each arm's
  /// elbow, wrist and hand where the pose sees them (a detector's box holds a raised arm too). Nothing
  /// when there is no anchor for `user_id` or too few keypoints are usable in both.
  std::optional<cv::Rect2f> follow(int user_id, const Pose& pose) const;

  /// follow(), and records its box when it gives one (the next step is limited from it): after a
  /// frame between searches, the box for the next. Returns whether it followed.
  bool advance(int user_id, const Pose& pose);

  /// The box recorded last for `user_id` (anchor() or advance()); nothing for another user or none.
  std::optional<cv::Rect2f> lastBox(int user_id) const;

  /// Whether an anchor is set (anchor() found enough keypoints); follow() may still fail on a frame.
  bool anchored() const { return !references_.empty(); }

  /// Forgets the anchor.
  void reset();

 private:
  struct Reference {
    std::string name;
    cv::Point2d in_box;  // (keypoint - box top-left) / box height: the shape's own units
  };
  /// follow()'s body box (the anchor box carried by the torso) and that box widened to the arms.
  std::optional<std::pair<cv::Rect2f, cv::Rect2f>> followBodyAndArms(int user_id, const Pose& pose) const;

  UserFollowerOptions options_;
  int user_id_ = -1;
  cv::Rect2f anchor_box_;    // the search's box with the arms that stuck out of it taken out
  cv::Rect2f anchor_whole_;  // the search's box
  std::array<bool, 4> brought_in_{};  // which edges (left, top, right, bottom) of the search's box an arm explained
  std::array<double, 4> edge_residual_{};  // the search's box minus the model's on its frame (left, top, right, bottom)
  cv::Rect2f last_box_;   // the user's box last recorded (widened to the arms)
  cv::Rect2f last_body_;  // ... and before widening: what the next step's scale and shift are limited from
  std::vector<Reference> references_;
};

/// Puts the follower's last box for the user of `people` (a prediction from the last search), cut to
/// the frame, in place of the search's, and marks people.user_followed; nothing when the follower has
/// no box for that user or the box lies outside the frame.
void followUser(const UserFollower& follower, FoundPeople& people);

/// The keypoints the follower reads: head, shoulders, hips, knees, ankles (not elbows or wrists,
/// which move with the gesture).
bool isFollowedKeypoint(const std::string& name);

}  // namespace urgr
