// PersonFinder: search plan, identities, user choice. Most tests drive it with a fake detector that
// sees a scripted world and, like the real one, misses people that are too small in its input; the
// last test runs the real detector on rendered far people (scripts/detector_render.py output).
#include <chrono>
#include <filesystem>
#include <fstream>
#include <map>
#include <thread>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>
#include <opencv2/imgcodecs.hpp>

#include "urgr/common/error.hpp"
#include "urgr/perception/person_detector.hpp"
#include "urgr/perception/person_finder.hpp"

namespace {

namespace fs = std::filesystem;

const cv::Size kFrame(640, 480);

struct Actor {
  cv::Rect2f box;
  float score;
  bool visible = true;
};

// Finds every visible actor lying wholly inside the region and at least `min_net_px` tall once the
// region is stretched to a 416-pixel net input (the real detector's weakness with small people).
struct FakeDetector {
  explicit FakeDetector(std::vector<Actor> scripted = {}) : actors(std::move(scripted)) {}
  std::vector<Actor> actors;
  double min_net_px = 50;
  int calls = 0;

  std::vector<urgr::PersonDetection> operator()(const cv::Mat&, const cv::Rect& region, float min_score) {
    ++calls;
    std::vector<urgr::PersonDetection> out;
    for (const auto& a : actors) {
      const bool inside = (cv::Rect2f(region) & a.box).area() >= a.box.area() * 0.999f;
      const bool strong = a.score >= (min_score > 0 ? min_score : 0.35f);
      if (a.visible && inside && strong && a.box.height * 416.0 / region.height >= min_net_px) {
        out.push_back({a.box, a.score});
      }
    }
    return out;
  }
};

urgr::PersonFinder::DetectFn wrap(FakeDetector& fake) {
  return [&fake](const cv::Mat& bgr, const cv::Rect& region, float min_score) { return fake(bgr, region, min_score); };
}

const cv::Mat& blankFrame() {
  static const cv::Mat frame(kFrame, CV_8UC3, cv::Scalar::all(100));
  return frame;
}

std::string errorOf(const urgr::PersonFinderOptions& options) {
  FakeDetector fake;
  try {
    urgr::PersonFinder finder(wrap(fake), options);
  } catch (const urgr::Error& e) {
    return e.what();
  }
  return "";
}

TEST(PersonFinder, InvalidOptionsAreErrorsNamingTheParameter) {
  urgr::PersonFinderOptions options;
  options.full_frame_every = 0;
  EXPECT_NE(errorOf(options).find("full_frame_every"), std::string::npos);
  options = {};
  options.tile_overlap = 0.9;
  EXPECT_NE(errorOf(options).find("tile_overlap"), std::string::npos);
  options = {};
  options.window_scale = 0.5;
  EXPECT_NE(errorOf(options).find("window_scale"), std::string::npos);
  EXPECT_THROW(urgr::userPolicyFromName("closest"), urgr::Error);
  EXPECT_EQ(urgr::userPolicyFromName("largest_box"), urgr::UserPolicy::LargestBox);
  EXPECT_STREQ(urgr::userPolicyName(urgr::UserPolicy::HighestScore), "highest_score");
}

TEST(PersonFinder, BadFramesAreErrors) {
  FakeDetector fake;
  urgr::PersonFinder finder(wrap(fake), {});
  EXPECT_THROW(finder.find(cv::Mat()), urgr::Error);
  EXPECT_THROW(finder.find(cv::Mat(48, 64, CV_8UC1, cv::Scalar(0))), urgr::Error);
  EXPECT_EQ(fake.calls, 0);
}

TEST(PersonFinder, PlainModeIsOneFullFramePass) {
  FakeDetector fake({{{300, 200, 30, 70}, 0.8f}});
  urgr::PersonFinderOptions options;
  options.small_person_search = false;
  urgr::PersonFinder finder(wrap(fake), options);
  for (int i = 0; i < 3; ++i) {
    const auto found = finder.find(blankFrame());
    EXPECT_EQ(found.passes, 1);
    ASSERT_EQ(found.regions.size(), 1u);
    EXPECT_EQ(found.regions[0], cv::Rect(0, 0, 640, 480));
    ASSERT_EQ(found.user, 0);
  }
}

TEST(PersonFinder, TilesOverlapAndCoverTheFrameWithinOneScan) {
  FakeDetector fake;
  urgr::PersonFinderOptions options;  // 3x3 tiles, 2 per frame while nobody is tracked
  urgr::PersonFinder finder(wrap(fake), options);
  cv::Mat covered(kFrame, CV_8U, cv::Scalar(0));
  std::vector<cv::Rect> tiles;
  for (int frame = 0; frame < 5; ++frame) {
    const auto found = finder.find(blankFrame());
    EXPECT_EQ(found.passes, 3) << "full frame + 2 tiles while searching";
    for (std::size_t r = 1; r < found.regions.size(); ++r) tiles.push_back(found.regions[r]);
  }
  ASSERT_GE(tiles.size(), 9u);
  for (std::size_t i = 0; i < 9; ++i) covered(tiles[i]).setTo(255);
  EXPECT_EQ(cv::countNonZero(covered), kFrame.area());
  // Neighbours share at least tile_overlap of a tile: a 48 px tall far person fits in the overlap.
  EXPECT_GE((tiles[0] & tiles[1]).width, static_cast<int>(0.25 * tiles[0].width) - 1);
  EXPECT_GE((tiles[0] & tiles[3]).height, 48);
  EXPECT_EQ(tiles[0].width * 3, tiles[0].height * 4) << "tiles keep the frame's aspect";
}

// A person small enough to need a tile stands far away, near the horizon: across the middle of a level
// camera's frame. The middle row of tiles is scanned first.
TEST(PersonFinder, TheMiddleRowOfTilesIsScannedFirst) {
  FakeDetector fake;
  urgr::PersonFinder finder(wrap(fake), {});
  std::vector<cv::Rect> tiles;
  for (int frame = 0; frame < 5; ++frame) {
    const auto found = finder.find(blankFrame());
    for (std::size_t r = 1; r < found.regions.size(); ++r) tiles.push_back(found.regions[r]);
  }
  ASSERT_GE(tiles.size(), 9u);
  for (std::size_t i = 0; i < 3; ++i) {
    EXPECT_LT(tiles[i].y, kFrame.height / 2) << "tile " << i;
    EXPECT_GT(tiles[i].br().y, kFrame.height / 2) << "tile " << i;
    EXPECT_GT(tiles[i].y, 0) << "tile " << i << " is of the top row";
    EXPECT_LT(tiles[i].br().y, kFrame.height) << "tile " << i << " is of the bottom row";
  }
  EXPECT_EQ(tiles[0].x, 0);
  EXPECT_EQ(tiles[2].br().x, kFrame.width) << "the middle row left to right";
}

TEST(PersonFinder, ForgetPeopleDropsTheUserAndNeverGivesTheirIdentityAgain) {
  FakeDetector fake({{{100, 100, 40, 100}, 0.9f}});
  urgr::PersonFinder finder(wrap(fake), {});
  EXPECT_EQ(finder.find(blankFrame()).user_id, 0);
  EXPECT_EQ(finder.find(blankFrame()).user_id, 0);
  finder.forgetPeople();
  const auto found = finder.find(blankFrame());
  EXPECT_EQ(found.user_id, 1) << "the person after a scene cut is not the user of before";
  EXPECT_EQ(found.people_seen, 2);
  EXPECT_EQ(found.regions[0], cv::Rect(0, 0, 640, 480)) << "nobody tracked: the whole frame is searched";
}

TEST(PersonFinder, SmallPersonMissedByThePlainPassIsFoundByTilesAndThenTracked) {
  FakeDetector fake({{{412, 300, 16, 40}, 0.6f}});  // ~35 px in the full-frame net input: missed there
  urgr::PersonFinderOptions plain;
  plain.small_person_search = false;
  urgr::PersonFinder plain_finder(wrap(fake), plain);
  for (int i = 0; i < 6; ++i) EXPECT_EQ(plain_finder.find(blankFrame()).user, -1);

  urgr::PersonFinder finder(wrap(fake), {});
  int first = -1;
  for (int i = 0; i < 12; ++i) {
    const auto found = finder.find(blankFrame());
    if (found.user >= 0 && first < 0) first = i;
    if (first >= 0 && i > first) {
      // Tracked: found every frame through the zoomed window, full frame only every 4th frame.
      ASSERT_EQ(found.user, 0) << "frame " << i;
      EXPECT_EQ(found.user_id, 0);
      EXPECT_LE(found.passes, 3);
    }
  }
  ASSERT_GE(first, 0);
  EXPECT_LE(first, 4) << "one scan of 9 tiles at 2 per frame";
}

TEST(PersonFinder, BystanderWalkingThroughDoesNotStealTheUser) {
  FakeDetector fake({{{300, 200, 40, 100}, 0.7f}});
  urgr::PersonFinder finder(wrap(fake), {});
  for (int i = 0; i < 5; ++i) ASSERT_EQ(finder.find(blankFrame()).user_id, 0);

  // A taller, more confident bystander walks from left to right in front of the user, hiding them
  // for a few frames.
  fake.actors.push_back({{60, 190, 48, 115}, 0.9f});
  for (int i = 0; i < 40; ++i) {
    Actor& bystander = fake.actors[1];
    bystander.box.x = 60 + 15.0f * i;
    fake.actors[0].visible = (bystander.box & fake.actors[0].box).area() < 0.5f * fake.actors[0].box.area();
    const auto found = finder.find(blankFrame());
    EXPECT_EQ(found.user_id, 0) << "frame " << i;
    if (found.user >= 0) {
      EXPECT_NEAR(found.persons[static_cast<std::size_t>(found.user)].box.x, 300, 1) << "frame " << i;
    }
  }
  const auto last = finder.find(blankFrame());
  EXPECT_EQ(last.people_seen, 2);
  ASSERT_GE(last.user, 0);
  EXPECT_NEAR(last.persons[static_cast<std::size_t>(last.user)].box.x, 300, 1);
}

TEST(PersonFinder, PolicyChoosesAmongNewPeople) {
  FakeDetector fake({{{100, 100, 40, 100}, 0.9f}, {{400, 100, 80, 200}, 0.6f}});
  urgr::PersonFinderOptions options;
  options.policy = urgr::UserPolicy::HighestScore;
  urgr::PersonFinder by_score(wrap(fake), options);
  auto found = by_score.find(blankFrame());
  ASSERT_GE(found.user, 0);
  EXPECT_EQ(found.persons[static_cast<std::size_t>(found.user)].box.x, 100);
  EXPECT_EQ(found.people_seen, 2);

  options.policy = urgr::UserPolicy::LargestBox;
  urgr::PersonFinder by_size(wrap(fake), options);
  found = by_size.find(blankFrame());
  ASSERT_GE(found.user, 0);
  EXPECT_EQ(found.persons[static_cast<std::size_t>(found.user)].box.x, 400);
}

// user_start_score: a weak box is kept and tracked but cannot make its person the user until one of
// their boxes reaches the start score; the user then keeps the role through weaker boxes.
TEST(PersonFinder, UserStartScoreKeepsWeakBoxesFromBecomingTheUser) {
  FakeDetector fake({{{100, 100, 40, 100}, 0.40f}});  // kept by the 0.35 threshold, below a 0.45 start
  urgr::PersonFinderOptions options;
  options.tiles_per_frame = 0;
  urgr::PersonFinder lenient(wrap(fake), options);
  EXPECT_GE(lenient.find(blankFrame()).user, 0) << "start score 0: any kept box may lead";

  options.user_start_score = 0.45f;
  urgr::PersonFinder strict(wrap(fake), options);
  for (int i = 0; i < 5; ++i) {
    const auto found = strict.find(blankFrame());
    ASSERT_EQ(found.persons.size(), 1u) << "the weak box is still reported (overlay, bystanders)";
    EXPECT_EQ(found.user, -1) << "frame " << i;
    EXPECT_EQ(found.user_id, -1);
  }
  fake.actors[0].score = 0.5f;  // one confident box: the same identity may now lead
  auto found = strict.find(blankFrame());
  ASSERT_EQ(found.user, 0);
  EXPECT_EQ(found.persons[0].id, 0) << "the identity tracked while weak";
  fake.actors[0].score = 0.38f;  // weaker again: still the user
  for (int i = 0; i < 3; ++i) EXPECT_EQ(strict.find(blankFrame()).user, 0);

  // Several people: the highest score that may lead, not the highest score.
  FakeDetector two({{{100, 100, 40, 100}, 0.42f}, {{400, 100, 40, 100}, 0.40f}});
  options.user_start_score = 0.41f;
  urgr::PersonFinder among(wrap(two), options);
  found = among.find(blankFrame());
  ASSERT_GE(found.user, 0);
  EXPECT_EQ(found.persons[static_cast<std::size_t>(found.user)].box.x, 100);
  options.user_start_score = 0.45f;
  options.policy = urgr::UserPolicy::Gesturing;
  urgr::PersonFinder gesturing(wrap(two), options);
  int asked = 0;
  gesturing.setGestureGuess([&](const cv::Mat&, const std::vector<urgr::PersonDetection>& people) {
    ++asked;
    return std::vector<double>(people.size(), 0.99);
  });
  EXPECT_EQ(gesturing.find(blankFrame()).user, -1) << "gesturing: nobody may lead, however they gesture";
  EXPECT_EQ(asked, 0) << "nobody to choose among: no guess read";
  two.actors[1].score = 0.5f;
  found = gesturing.find(blankFrame());
  ASSERT_GE(found.user, 0);
  EXPECT_EQ(found.persons[static_cast<std::size_t>(found.user)].box.x, 400) << "the one who may lead";

  options.user_start_score = 1.5f;
  EXPECT_NE(errorOf(options).find("user_start_score"), std::string::npos);
}

// user_min_height_ratio: a box wider than a person's cannot start a user; a user whose box widens
// (an arm stretched out near the camera) stays the user.
TEST(PersonFinder, UserMinHeightRatioKeepsWideBoxesFromBecomingTheUser) {
  FakeDetector fake({{{100, 100, 120, 90}, 0.9f}, {{400, 100, 40, 100}, 0.5f}});  // wide and confident; upright
  urgr::PersonFinderOptions options;
  options.tiles_per_frame = 0;
  options.user_min_height_ratio = 1.0;
  urgr::PersonFinder finder(wrap(fake), options);
  auto found = finder.find(blankFrame());
  ASSERT_EQ(found.persons.size(), 2u);
  ASSERT_GE(found.user, 0);
  EXPECT_EQ(found.persons[static_cast<std::size_t>(found.user)].box.x, 400) << "the upright one, not the best score";
  fake.actors[1].box = {400, 100, 110, 100};  // the user's box widens: still the user
  for (int i = 0; i < 3; ++i) {
    found = finder.find(blankFrame());
    ASSERT_GE(found.user, 0);
    EXPECT_EQ(found.persons[static_cast<std::size_t>(found.user)].box.x, 400);
  }
  FakeDetector wide_only({{{100, 100, 120, 90}, 0.9f}});
  urgr::PersonFinder nobody(wrap(wide_only), options);
  EXPECT_EQ(nobody.find(blankFrame()).user, -1);
  options.user_min_height_ratio = 0.0;
  urgr::PersonFinder any_shape(wrap(wide_only), options);
  EXPECT_EQ(any_shape.find(blankFrame()).user, 0);
  options.user_min_height_ratio = -1;
  EXPECT_NE(errorOf(options).find("user_min_height_ratio"), std::string::npos);
}

// gesturing: the guess reads the people best score first (the tracked user first), at most
// gesture_candidates of them, and only when there is a choice. Untracked: the most likely gesturing
// above 0.5, else the highest score. Tracked: a user below 0.5 hands over to someone at gesture_handover.
TEST(PersonFinder, GesturingPolicyChoosesAndHandsOverByTheGestureGuess) {
  // x 100: score 0.6; x 400: 0.9; x 250: 0.7; x 550: 0.5 (never read with gesture_candidates 3 untracked)
  FakeDetector fake({{{100, 100, 40, 100}, 0.6f}, {{400, 100, 40, 100}, 0.9f}, {{250, 100, 40, 100}, 0.7f},
                     {{550, 100, 40, 100}, 0.5f}});
  urgr::PersonFinderOptions options;
  options.policy = urgr::UserPolicy::Gesturing;
  options.tiles_per_frame = 0;
  urgr::PersonFinder finder(wrap(fake), options);
  EXPECT_THROW(finder.find(blankFrame()), urgr::Error) << "gesturing without a guess is a setup error";

  urgr::PersonFinder chosen(wrap(fake), options);
  std::map<float, double> gesturing_at_x = {{100.f, 0.7}, {400.f, 0.1}, {250.f, 0.6}, {550.f, 0.99}};
  std::vector<std::vector<float>> reads;  // the x of each person read, per call
  chosen.setGestureGuess([&](const cv::Mat&, const std::vector<urgr::PersonDetection>& people) {
    reads.emplace_back();
    std::vector<double> out;
    for (const auto& p : people) {
      reads.back().push_back(p.box.x);
      out.push_back(gesturing_at_x.at(p.box.x));
    }
    return out;
  });
  const auto user_x = [](const urgr::FoundPeople& found) {
    return found.user >= 0 ? found.persons[static_cast<std::size_t>(found.user)].box.x : -1.f;
  };
  auto found = chosen.find(blankFrame());
  ASSERT_EQ(reads.size(), 1u);
  EXPECT_EQ(reads[0], (std::vector<float>{400, 250, 100})) << "best score first, gesture_candidates of them";
  EXPECT_EQ(user_x(found), 100) << "the most likely gesturing, not the highest score";

  found = chosen.find(blankFrame());
  ASSERT_EQ(reads.size(), 2u);
  EXPECT_EQ(reads[1], (std::vector<float>{100, 400, 250})) << "tracked: the user first, then the best others";
  EXPECT_EQ(user_x(found), 100) << "a user at 0.7 is gesturing: kept";

  gesturing_at_x[100.f] = 0.2;  // the user stops; the x 250 person at 0.6 is below gesture_handover
  EXPECT_EQ(user_x(chosen.find(blankFrame())), 100);
  gesturing_at_x[250.f] = 0.85;
  EXPECT_EQ(user_x(chosen.find(blankFrame())), 250) << "a user below 0.5 hands over at >= 0.8";
  gesturing_at_x[100.f] = 0.9;  // the old user gestures again: the new one is gesturing, kept
  EXPECT_EQ(user_x(chosen.find(blankFrame())), 250);

  chosen.reset();
  for (auto& [x, p] : gesturing_at_x) p = 0.3;  // nobody gesturing: the highest score
  EXPECT_EQ(user_x(chosen.find(blankFrame())), 400);

  FakeDetector alone({{{100, 100, 40, 100}, 0.6f}});
  urgr::PersonFinder single(wrap(alone), options);
  int asked = 0;
  single.setGestureGuess([&](const cv::Mat&, const std::vector<urgr::PersonDetection>& people) {
    ++asked;
    return std::vector<double>(people.size(), 0.0);
  });
  EXPECT_GE(single.find(blankFrame()).user, 0);
  EXPECT_EQ(asked, 0) << "one person: no choice to make";

  urgr::PersonFinder short_answer(wrap(fake), options);
  short_answer.setGestureGuess([](const cv::Mat&, const std::vector<urgr::PersonDetection>&) {
    return std::vector<double>{0.9};
  });
  EXPECT_THROW(short_answer.find(blankFrame()), urgr::Error) << "one value for three people";

  EXPECT_EQ(urgr::userPolicyFromName("gesturing"), urgr::UserPolicy::Gesturing);
  EXPECT_STREQ(urgr::userPolicyName(urgr::UserPolicy::Gesturing), "gesturing");
  options.gesture_candidates = 1;
  EXPECT_NE(errorOf(options).find("gesture_candidates"), std::string::npos);
  options.gesture_candidates = 3;
  options.gesture_handover = 0.4;
  EXPECT_NE(errorOf(options).find("gesture_handover"), std::string::npos);
}

// The search's record of the guess (urgr_bench's user_guess stage): whom it read and for how long, on
// the search's own frame only; nothing when it had no choice to make.
TEST(PersonFinder, TheSearchRecordsWhomTheGestureGuessReadAndForHowLong) {
  FakeDetector fake({{{100, 100, 40, 100}, 0.6f}, {{400, 100, 40, 100}, 0.9f}, {{250, 100, 40, 100}, 0.7f}});
  urgr::PersonFinderOptions options;
  options.policy = urgr::UserPolicy::Gesturing;
  options.tiles_per_frame = 0;
  options.gesture_candidates = 2;
  urgr::PersonFinder finder(wrap(fake), options);
  finder.setGestureGuess([](const cv::Mat&, const std::vector<urgr::PersonDetection>& people) {
    std::this_thread::sleep_for(std::chrono::milliseconds(30));  // a guess that takes at least 30 ms
    return std::vector<double>(people.size(), 0.9);
  });
  const urgr::FoundPeople found = finder.find(blankFrame());
  EXPECT_EQ(found.people_guessed, 2) << "gesture_candidates of the three";
  EXPECT_GE(found.guess_ms, 30.0);
  EXPECT_LT(found.guess_ms, 30000.0) << "milliseconds, not microseconds";
  EXPECT_EQ(urgr::predictFound(found, 0, true).people_guessed, 2) << "frames_ahead 0 is the search's own frame";
  const urgr::FoundPeople later = urgr::predictFound(found, 1, true);
  EXPECT_EQ(later.people_guessed, 0) << "no guess ran on a predicted frame";
  EXPECT_EQ(later.guess_ms, 0.0);

  FakeDetector alone({{{100, 100, 40, 100}, 0.6f}});
  urgr::PersonFinder single(wrap(alone), options);
  single.setGestureGuess([](const cv::Mat&, const std::vector<urgr::PersonDetection>& people) {
    return std::vector<double>(people.size(), 0.9);
  });
  const urgr::FoundPeople one = single.find(blankFrame());
  EXPECT_EQ(one.people_guessed, 0) << "one person: the guess did not run";
  EXPECT_EQ(one.guess_ms, 0.0);
}

TEST(PersonFinder, UserGoneLongerThanMaxMissedHandsOverToTheNextPerson) {
  FakeDetector fake({{{100, 100, 40, 100}, 0.9f}, {{400, 100, 40, 100}, 0.6f}});
  urgr::PersonFinderOptions options;
  options.max_missed = 3;
  urgr::PersonFinder finder(wrap(fake), options);
  EXPECT_EQ(finder.find(blankFrame()).user_id, 0);
  fake.actors[0].visible = false;
  int handed_over_at = -1;
  for (int i = 0; i < 20 && handed_over_at < 0; ++i) {
    const auto found = finder.find(blankFrame());
    if (found.user_id != 0) handed_over_at = i;
    EXPECT_EQ(found.user, found.user_id == 0 ? -1 : 0) << "a user not seen now has no box this frame";
  }
  ASSERT_GE(handed_over_at, 3) << "the user survives max_missed frames where searched";
  EXPECT_LE(handed_over_at, 16);
  EXPECT_EQ(finder.find(blankFrame()).user_id, 1);
  finder.reset();
  EXPECT_EQ(finder.find(blankFrame()).people_seen, 1);
}

// A search every 10th frame (the asynchronous search's schedule) counts the whole gap as missed: one
// missed window must not drop the user (max_missed 8 < 10), a second one does.
TEST(PersonFinder, TheUserOutlivesOneMissedSearchAfterAGapButNotTwo) {
  FakeDetector fake({{{100, 100, 40, 100}, 0.9f}, {{400, 100, 40, 100}, 0.6f}});
  urgr::PersonFinderOptions options;
  options.max_missed = 8;
  urgr::PersonFinder finder(wrap(fake), options);
  ASSERT_EQ(finder.find(blankFrame()).user_id, 0);
  fake.actors[0].visible = false;
  const urgr::FoundPeople missed = finder.find(blankFrame(), 10);
  EXPECT_EQ(missed.user, -1) << "not seen on this frame: no box";
  EXPECT_EQ(missed.user_id, 0) << "one missed search after a 10-frame gap keeps the identity";
  fake.actors[0].visible = true;
  const urgr::FoundPeople back = finder.find(blankFrame(), 1);
  ASSERT_GE(back.user, 0);
  EXPECT_EQ(back.user_id, 0) << "found again as the same user";
  EXPECT_EQ(back.persons[static_cast<std::size_t>(back.user)].box.x, 100);

  fake.actors[0].visible = false;
  EXPECT_EQ(finder.find(blankFrame(), 10).user_id, 0);
  EXPECT_NE(finder.find(blankFrame(), 1).user_id, 0) << "a second missed search past max_missed frames drops them";
}

TEST(PersonFinder, TrackedUserIsFollowedThroughWeakerDetectionsInTheWindowOnly) {
  FakeDetector fake({{{300, 200, 30, 70}, 0.6f}, {{100, 200, 30, 70}, 0.3f}});  // the second: too weak to start
  urgr::PersonFinder finder(wrap(fake), {});
  auto found = finder.find(blankFrame());
  ASSERT_EQ(found.persons.size(), 1u);
  fake.actors[0].score = 0.3f;  // the user turns away: weaker, but above window_score_threshold 0.25
  for (int i = 0; i < 8; ++i) {
    found = finder.find(blankFrame());
    ASSERT_GE(found.user, 0) << "frame " << i;
    EXPECT_EQ(found.persons[static_cast<std::size_t>(found.user)].box.x, 300);
    EXPECT_EQ(found.people_seen, 1) << "the weak stranger never becomes a person";
  }
}

TEST(PersonFinder, MovingUserKeepsIdentityWithCentreMatching) {
  // A small user walking fast sideways (more than a box width per frame): IoU with the last box is
  // zero, the constant-velocity prediction plus centre distance keeps the identity.
  FakeDetector fake({{{100, 300, 16, 40}, 0.8f}});
  fake.min_net_px = 1;
  urgr::PersonFinder finder(wrap(fake), {});
  for (int i = 0; i < 20; ++i) {
    fake.actors[0].box.x = 100 + 20.0f * i;
    const auto found = finder.find(blankFrame());
    EXPECT_EQ(found.user_id, 0) << "frame " << i;
    EXPECT_EQ(found.people_seen, 1) << "frame " << i;
  }
}

// --- the real detector on rendered far people ------------------------------------------------

struct Rendered {
  cv::Mat image;
  cv::Rect2f box;
  double distance_m;
};

std::vector<Rendered> renderedAt(double distance_m) {
  const fs::path folder = fs::path(URGR_TEST_IMAGES_DIR) / "rendered";
  std::ifstream labels(folder / "labels.jsonl");
  EXPECT_TRUE(labels.good()) << (folder / "labels.jsonl") << " missing: scripts/detector_render.py makes it";
  std::vector<Rendered> out;
  std::string line;
  while (std::getline(labels, line)) {
    const auto doc = nlohmann::json::parse(line);
    if (std::abs(doc["distance_m"].get<double>() - distance_m) > 0.5) continue;
    const auto b = doc["person_box"];
    out.push_back({cv::imread((folder / doc["image"].get<std::string>()).string()),
                   cv::Rect2f(b[0].get<float>(), b[1].get<float>(), b[2].get<float>(), b[3].get<float>()),
                   doc["distance_m"].get<double>()});
  }
  return out;
}

double iou(const cv::Rect2f& a, const cv::Rect2f& b) {
  const double inter = (a & b).area();
  return inter / (a.area() + b.area() - inter);
}

TEST(PersonFinderRealDetector, RenderedPersonAt20MetresIsFoundByTheStrategy) {
  urgr::PersonDetector detector(std::string(URGR_SOURCE_DIR) + "/models/person_detector.onnx", {});
  const auto scenes = renderedAt(20);
  ASSERT_GE(scenes.size(), 3u);
  int plain_hits = 0, strategy_hits = 0;
  for (const auto& scene : scenes) {
    ASSERT_FALSE(scene.image.empty());
    ASSERT_LT(scene.box.height, 50) << "a 20 m person is ~44 px tall at 65 deg HFOV";
    for (const auto& d : detector.detect(scene.image)) {
      if (iou(d.box, scene.box) >= 0.5) {
        ++plain_hits;
        break;
      }
    }
    // A still user, as while gesturing: found when a box covers them in any of the 4 frames after
    // one scan of the tiles (one full-frame period), the criterion of urgr_detector_eval.
    urgr::PersonFinder finder(detector, {});
    bool hit = false;
    for (int frame = 0; frame < 6; ++frame) {
      const auto found = finder.find(scene.image);
      for (const auto& p : found.persons) hit = hit || (frame >= 2 && iou(p.box, scene.box) >= 0.5);
    }
    strategy_hits += hit;
  }
  std::cout << "rendered 20 m person: plain pass found " << plain_hits << "/" << scenes.size()
            << ", strategy found " << strategy_hits << "/" << scenes.size() << "\n";
  EXPECT_EQ(strategy_hits, static_cast<int>(scenes.size()));
  EXPECT_GE(strategy_hits, plain_hits);
}

}  // namespace
