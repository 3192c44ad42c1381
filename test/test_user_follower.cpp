// Following the user's box by the body pose between searches (user_follower.hpp).
#include <limits>

#include <gtest/gtest.h>

#include "urgr/common/error.hpp"
#include "urgr/perception/user_follower.hpp"
#include "standing_pose.hpp"

namespace {

urgr::Pose personIn(const cv::Rect2f& box, float score = 0.9f) { return urgr_test::standingPose(box, score); }

void expectBox(const std::optional<cv::Rect2f>& got, const cv::Rect2f& want) {
  ASSERT_TRUE(got.has_value());
  EXPECT_NEAR(got->x, want.x, 1e-3);
  EXPECT_NEAR(got->y, want.y, 1e-3);
  EXPECT_NEAR(got->width, want.width, 1e-3);
  EXPECT_NEAR(got->height, want.height, 1e-3);
}

const cv::Rect2f kBox(200, 100, 40, 100);

TEST(UserFollower, CarriesTheBoxWhereTheBodyMovedAndScaled) {
  urgr::UserFollower follower;
  follower.anchor(3, kBox, personIn(kBox));
  expectBox(follower.follow(3, personIn(kBox)), kBox);
  const cv::Rect2f walked(212, 96, 40, 100);
  expectBox(follower.follow(3, personIn(walked)), walked);
  const cv::Rect2f nearer(195, 95, 44, 110);  // 10 % larger: within one step
  expectBox(follower.follow(3, personIn(nearer)), nearer);
  // The box changes by at most 15 % a step: a person 30 % larger is followed in steps.
  const cv::Rect2f much_nearer(190, 90, 52, 130);
  const auto first = follower.follow(3, personIn(much_nearer));
  ASSERT_TRUE(first.has_value());
  EXPECT_NEAR(first->height, 115, 1e-3);
  EXPECT_TRUE(follower.advance(3, personIn(much_nearer)));
  EXPECT_TRUE(follower.advance(3, personIn(much_nearer)));
  expectBox(follower.lastBox(3), much_nearer);
}

TEST(UserFollower, TheTorsoPlacesTheBoxARaisedArmWidensIt) {
  urgr::UserFollower follower;
  follower.anchor(0, kBox, personIn(kBox));
  // Arms at the sides (inside the box): the box as anchored.
  expectBox(follower.follow(0, personIn(kBox)), kBox);
  // The right arm raised above the head: the box grows upward to hold its hand (and a margin), nothing else.
  urgr::Pose raised = personIn(kBox);
  for (urgr::Keypoint& k : raised.keypoints) {
    if (k.name == "right_elbow") k.point = {232, 95};
    if (k.name == "right_wrist") k.point = {234, 75};
  }
  const auto box = follower.follow(0, raised);
  ASSERT_TRUE(box.has_value());
  const float hand_y = 75 + 0.3f * (75 - 95);  // past the wrist along the forearm
  EXPECT_NEAR(box->y, hand_y - 0.04f * 100, 1e-3);
  EXPECT_NEAR(box->y + box->height, kBox.y + kBox.height, 1e-3);
  EXPECT_NEAR(box->x, kBox.x, 1e-3);
  EXPECT_NEAR(box->width, kBox.width, 1e-3);
  // The next step is limited from the body, not from the widened box: the arm coming down gives the
  // anchored box back.
  EXPECT_TRUE(follower.advance(0, raised));
  expectBox(follower.follow(0, personIn(kBox)), kBox);
}

TEST(UserFollower, AnArmHeldOutAtTheSearchDoesNotKeepTheBoxWideAfterItDrops) {
  // The search found the user with the right arm held out: the detector's box reaches past the hand.
  urgr::Pose held_out = personIn(kBox);
  for (urgr::Keypoint& k : held_out.keypoints) {
    if (k.name == "right_elbow") k.point = {250, 120};
    if (k.name == "right_wrist") k.point = {270, 120};
  }
  const cv::Rect2f searched(200, 100, 82, 100);
  urgr::UserFollower follower;
  follower.anchor(0, searched, held_out);
  // The arm still out: the search's box.
  expectBox(follower.follow(0, held_out), searched);
  // The arm down (both arms seen at the sides): the box comes in to the body, about the box of a
  // person standing there (kBox), not the search's 82 px.
  const auto dropped = follower.follow(0, personIn(kBox));
  ASSERT_TRUE(dropped.has_value());
  EXPECT_NEAR(dropped->x, kBox.x, 1e-3);
  EXPECT_NEAR(dropped->x + dropped->width, kBox.x + kBox.width, 3.0);
  EXPECT_NEAR(dropped->y, kBox.y, 1e-3);
  EXPECT_NEAR(dropped->height, kBox.height, 1e-3);
  // The arm not seen (too weak to read): it may still be out, so the search's edge stays.
  urgr::Pose unseen = personIn(kBox);
  for (urgr::Keypoint& k : unseen.keypoints) {
    if (k.name == "right_elbow" || k.name == "right_wrist") k.score = 0.1f;
  }
  expectBox(follower.follow(0, unseen), searched);
  // A raised arm at the search likewise: its box's top comes down to the head once the arm is down.
  urgr::Pose raised = personIn(kBox);
  for (urgr::Keypoint& k : raised.keypoints) {
    if (k.name == "right_elbow") k.point = {232, 90};
    if (k.name == "right_wrist") k.point = {234, 65};
  }
  const cv::Rect2f searched_raised(200, 55, 40, 145);
  follower.anchor(0, searched_raised, raised);
  expectBox(follower.follow(0, raised), searched_raised);
  const auto lowered = follower.follow(0, personIn(kBox));
  ASSERT_TRUE(lowered.has_value());
  EXPECT_NEAR(lowered->y, kBox.y, 4.0);
  EXPECT_NEAR(lowered->y + lowered->height, kBox.y + kBox.height, 1e-3);
}

TEST(UserFollower, FollowsNothingWithoutAnAnchorOrEnoughKeypoints) {
  urgr::UserFollower follower;
  EXPECT_FALSE(follower.follow(0, personIn(kBox)).has_value());  // no anchor
  follower.anchor(0, kBox, personIn(kBox));
  EXPECT_FALSE(follower.follow(1, personIn(kBox)).has_value());  // another user
  EXPECT_FALSE(follower.lastBox(1).has_value());
  EXPECT_FALSE(follower.follow(0, personIn(kBox, 0.1f)).has_value());  // keypoints too weak
  EXPECT_FALSE(follower.follow(0, urgr::Pose{}).has_value());
  // A jump of more than half the box height: the net on someone else, not the user walking.
  EXPECT_FALSE(follower.follow(0, personIn(cv::Rect2f(300, 100, 40, 100))).has_value());
  // An anchor on a pose too weak to read leaves no anchor.
  follower.anchor(0, kBox, personIn(kBox, 0.1f));
  EXPECT_FALSE(follower.lastBox(0).has_value());
  EXPECT_FALSE(follower.follow(0, personIn(kBox)).has_value());
  // A NaN keypoint is not used; the rest still follow.
  follower.anchor(0, kBox, personIn(kBox));
  urgr::Pose holed = personIn(kBox);
  holed.keypoints[0].point.x = std::numeric_limits<float>::quiet_NaN();
  expectBox(follower.follow(0, holed), kBox);
  follower.reset();
  EXPECT_FALSE(follower.follow(0, personIn(kBox)).has_value());
}

TEST(UserFollower, FollowUserPutsTheFollowedBoxInPlaceOfTheSearchs) {
  urgr::UserFollower follower;
  follower.anchor(7, kBox, personIn(kBox));
  ASSERT_TRUE(follower.advance(7, personIn(cv::Rect2f(210, 100, 40, 100))));
  urgr::FoundPeople people;
  people.frame = cv::Size(640, 480);
  people.persons.push_back({5, cv::Rect2f(10, 10, 20, 50), 0.9f, 3, {0, 0}});
  people.persons.push_back({7, kBox, 0.8f, 3, {0, 0}});
  people.user = 1;
  people.user_id = 7;
  urgr::followUser(follower, people);
  EXPECT_TRUE(people.user_followed);
  EXPECT_EQ(people.persons[1].box, cv::Rect2f(210, 100, 40, 100));
  EXPECT_EQ(people.persons[0].box, cv::Rect2f(10, 10, 20, 50));  // only the user
  // A box past the frame is not used.
  follower.anchor(7, cv::Rect2f(700, 100, 40, 100), personIn(cv::Rect2f(700, 100, 40, 100)));
  people.persons[1].box = kBox;
  people.user_followed = false;
  urgr::followUser(follower, people);
  EXPECT_FALSE(people.user_followed);
  EXPECT_EQ(people.persons[1].box, kBox);
}

TEST(UserFollower, BadOptionsAreErrors) {
  urgr::UserFollowerOptions options;
  options.min_keypoints = 1;
  EXPECT_THROW(urgr::UserFollower{options}, urgr::Error);
  options = {};
  options.max_scale_step = -0.1;
  EXPECT_THROW(urgr::UserFollower{options}, urgr::Error);
  options = {};
  options.max_shift = 0;
  EXPECT_THROW(urgr::UserFollower{options}, urgr::Error);
}

}  // namespace
