// When the person search runs: on every Nth frame (search.detect_every) with the boxes
// predicted between searches, and on its own thread (search.asynchronous) with every frame located by
// the newest completed search. Fake detectors and searches read the frame's number from its first
// pixel and place one person moving 6 px per frame to the right, so every expected box is known.
#include <atomic>
#include <cerrno>
#include <cmath>
#include <chrono>
#include <condition_variable>
#include <future>
#include <mutex>
#include <set>
#include <thread>

#ifdef __linux__
#include <sys/resource.h>
#include <sys/syscall.h>
#include <unistd.h>
#endif

#include <gtest/gtest.h>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "urgr/common/error.hpp"
#include "urgr/perception/pipelined_recognizer.hpp"
#include "urgr/perception/recognizer.hpp"
#include "standing_pose.hpp"

namespace {

using Clock = std::chrono::steady_clock;
const cv::Size kFrame(640, 480);
constexpr float kStep = 6.0f;  // the person's motion, px per frame

// `grey`: the picture; frames of two greys are two scenes (a scene cut between them).
cv::Mat numberedFrame(int n, cv::Size size = kFrame, int grey = 90) {
  cv::Mat frame(size, CV_8UC3, cv::Scalar::all(grey));
  frame.at<cv::Vec3b>(0, 0) = cv::Vec3b(static_cast<uchar>(n % 256), static_cast<uchar>(n / 256), 0);
  return frame;
}

int frameNumber(const cv::Mat& frame) {
  const cv::Vec3b pixel = frame.at<cv::Vec3b>(0, 0);
  return pixel[0] + 256 * pixel[1];
}

// 100 px tall: the user's window would exceed the frame, so every search is one whole-frame pass
// plus the round-robin tiles, which cut the person and drop them.
cv::Rect2f personOn(int n) { return {100.0f + kStep * n, 200.0f, 40.0f, 100.0f}; }

struct FakeDetector {
  std::set<int> frames_searched;
  std::set<int> hidden;  // frames where the person is not there
  std::vector<urgr::PersonDetection> operator()(const cv::Mat& bgr, const cv::Rect& region, float) {
    const int n = frameNumber(bgr);
    frames_searched.insert(n);
    const cv::Rect2f box = personOn(n);
    if (hidden.count(n) || (cv::Rect2f(region) & box).area() < box.area() * 0.999f) return {};
    return {{box, 0.9f}};
  }
};

urgr::PersonFinder::DetectFn wrap(FakeDetector& fake) {
  return [&fake](const cv::Mat& bgr, const cv::Rect& region, float threshold) { return fake(bgr, region, threshold); };
}

urgr::RecognizerConfig everyNth(int n, bool predict_motion = true) {  // the core's default: false
  urgr::RecognizerConfig config;
  config.search.detect_every = n;
  config.search.predict_motion = predict_motion;
  return config;
}

TEST(SearchSchedule, InvalidSchedulesAreErrorsNamingTheField) {
  const auto error = [](const urgr::RecognizerConfig& config) -> std::string {
    try {
      config.validate();
    } catch (const urgr::Error& e) {
      return e.what();
    }
    return "";
  };
  urgr::RecognizerConfig config = everyNth(0);
  EXPECT_NE(error(config).find("detect_every"), std::string::npos) << error(config);
  config = everyNth(2);
  config.search.asynchronous = true;  // the search offered every 2nd frame
  EXPECT_EQ(error(config), "");
  config = {};
  config.search.scene_cut_threshold = -1;
  EXPECT_NE(error(config).find("scene_cut_threshold"), std::string::npos) << error(config);
  config.search.scene_cut_threshold = std::nan("");
  EXPECT_NE(error(config).find("scene_cut_threshold"), std::string::npos) << error(config);
  config = {};
  config.search.search_nice = 20;
  EXPECT_NE(error(config).find("async_search_nice"), std::string::npos) << error(config);
  config = {};
  config.search.max_age_s = 0;
  EXPECT_NE(error(config).find("max_search_age_s"), std::string::npos) << error(config);
  EXPECT_EQ(error(everyNth(3)), "");
}

TEST(SearchSchedule, DetectEveryOneIsThePersonFindersSearchOnEveryFrame) {
  FakeDetector for_recognizer, for_finder;
  for_recognizer.hidden = for_finder.hidden = {7, 8};
  urgr::Recognizer recognizer(everyNth(1), wrap(for_recognizer));
  urgr::PersonFinder finder(wrap(for_finder), urgr::PersonFinderOptions{});
  for (int n = 0; n < 20; ++n) {
    SCOPED_TRACE("frame " + std::to_string(n));
    const cv::Mat frame = numberedFrame(n);
    const urgr::Recognition r = recognizer.recognize(frame);
    const urgr::FoundPeople found = finder.find(frame);
    ASSERT_EQ(r.persons.size(), found.persons.size());
    for (std::size_t p = 0; p < found.persons.size(); ++p) EXPECT_EQ(r.persons[p].box, found.persons[p].box);
    EXPECT_EQ(r.user, found.user);
    EXPECT_EQ(r.user_id, found.user_id);
    EXPECT_EQ(r.search_regions, found.regions);
    EXPECT_EQ(r.search_age_frames, 0);
    EXPECT_FALSE(r.search_stale);
  }
  EXPECT_EQ(for_recognizer.frames_searched.size(), 20u);
}

TEST(SearchSchedule, WithDetectEveryThreeTheFramesBetweenGetTheLastSearchPredictedForward) {
  FakeDetector fake;
  urgr::Recognizer recognizer(everyNth(3), wrap(fake));
  std::vector<urgr::Recognition> results;
  for (int n = 0; n < 30; ++n) results.push_back(recognizer.recognize(numberedFrame(n)));
  std::set<int> expected_searches;
  for (int n = 0; n < 30; n += 3) expected_searches.insert(n);
  EXPECT_EQ(fake.frames_searched, expected_searches);

  for (int n = 0; n < 30; ++n) {
    SCOPED_TRACE("frame " + std::to_string(n));
    const urgr::Recognition& r = results[static_cast<std::size_t>(n)];
    EXPECT_EQ(r.search_age_frames, n % 3);
    EXPECT_EQ(r.search_regions.empty(), n % 3 != 0) << "regions are searched on search frames only";
    ASSERT_TRUE(r.user_found());
    EXPECT_EQ(r.user_id, 0);
    const cv::Rect2f& box = r.persons[static_cast<std::size_t>(r.user)].box;
    if (n % 3 == 0) {
      EXPECT_EQ(box, personOn(n));
    } else {
      // The last search's box moved by the track's velocity, a running mean of the per-frame motion
      // that starts at 0 and halves its error at every search: within a pixel from the fifth search.
      const urgr::Recognition& searched = results[static_cast<std::size_t>(n - n % 3)];
      const cv::Rect2f& from = searched.persons[static_cast<std::size_t>(searched.user)].box;
      if (n > 3) {  // after the first search the track has no velocity yet
        EXPECT_GT(box.x, from.x) << "the predicted box must move with the person";
      } else {
        EXPECT_EQ(box, from);
      }
      EXPECT_EQ(box.y, from.y);
      EXPECT_EQ(box.size(), from.size());
      if (n >= 12) {
        EXPECT_NEAR(box.x, personOn(n).x, 1.0);
      }
    }
  }
}

TEST(SearchSchedule, WithoutMotionPredictionTheBoxStaysWhereTheSearchFoundIt) {
  FakeDetector fake;
  urgr::Recognizer recognizer(everyNth(3, false), wrap(fake));
  for (int n = 0; n < 12; ++n) {
    const urgr::Recognition r = recognizer.recognize(numberedFrame(n));
    ASSERT_TRUE(r.user_found()) << "frame " << n;
    EXPECT_EQ(r.persons[static_cast<std::size_t>(r.user)].box, personOn(n - n % 3)) << "frame " << n;
  }
}

// A search that missed the user is not held for the frames after it (they would go without a user
// until the schedule's next search): the next frame is searched, and the user found there keeps their
// identity; the schedule goes on from that search.
TEST(SearchSchedule, ASearchThatMissedTheUserIsFollowedByASearchOnTheNextFrame) {
  FakeDetector fake;
  fake.hidden = {6, 7};
  urgr::Recognizer recognizer(everyNth(3), wrap(fake));
  for (int n = 0; n < 14; ++n) {
    const urgr::Recognition r = recognizer.recognize(numberedFrame(n));
    EXPECT_EQ(r.user_found(), n != 6 && n != 7) << "frame " << n;
    EXPECT_EQ(r.user_id, 0) << "frame " << n << ": the identity lives on (max_missed), unseen or found again";
  }
  EXPECT_EQ(fake.frames_searched, (std::set<int>{0, 3, 6, 7, 8, 11}));
}

TEST(SearchSchedule, AFrameOfAnotherSizeIsSearchedAtOnce) {
  FakeDetector fake;
  urgr::Recognizer recognizer(everyNth(5), wrap(fake));
  recognizer.recognize(numberedFrame(0));
  recognizer.recognize(numberedFrame(1));
  const urgr::Recognition r = recognizer.recognize(numberedFrame(2, cv::Size(800, 600)));
  EXPECT_EQ(r.search_age_frames, 0);
  EXPECT_EQ(fake.frames_searched, (std::set<int>{0, 2}));
}

// A cut to another picture (a clip's cut, a looped bag, a bumped camera): the boxes held from the
// last search would crop where somebody stood in the other picture. The cut frame is searched at
// once, and whoever it finds is a new identity, not the user of before.
TEST(SearchSchedule, ASceneCutIsSearchedAtOnceAndItsPersonIsANewIdentity) {
  FakeDetector fake;
  urgr::Recognizer recognizer(everyNth(5), wrap(fake));
  for (int n = 0; n < 3; ++n) {
    const urgr::Recognition r = recognizer.recognize(numberedFrame(n));
    EXPECT_EQ(r.scene_cut, n == 0) << "frame " << n << ": the first frame is a cut, its followers are not";
    EXPECT_EQ(r.user_id, 0);
  }
  const urgr::Recognition cut = recognizer.recognize(numberedFrame(3, kFrame, 200));
  EXPECT_TRUE(cut.scene_cut);
  EXPECT_EQ(cut.search_age_frames, 0) << "searched on its own frame, two frames before the schedule's";
  ASSERT_TRUE(cut.user_found());
  EXPECT_EQ(cut.user_id, 1) << "the person after the cut must not inherit the user's identity";
  const urgr::Recognition after = recognizer.recognize(numberedFrame(4, kFrame, 200));
  EXPECT_FALSE(after.scene_cut);
  EXPECT_EQ(after.search_age_frames, 1) << "the schedule counts from the cut's search";
  EXPECT_EQ(after.user_id, 1);
  EXPECT_EQ(fake.frames_searched, (std::set<int>{0, 3}));
}

TEST(SearchSchedule, WithTheSceneCutTestOffACutWaitsForTheSchedule) {
  FakeDetector fake;
  urgr::RecognizerConfig config = everyNth(5);
  config.search.scene_cut_threshold = 0;
  urgr::Recognizer recognizer(config, wrap(fake));
  for (int n = 0; n < 3; ++n) recognizer.recognize(numberedFrame(n));
  const urgr::Recognition cut = recognizer.recognize(numberedFrame(3, kFrame, 200));
  EXPECT_FALSE(cut.scene_cut);
  EXPECT_EQ(cut.search_age_frames, 3);
  EXPECT_EQ(cut.user_id, 0);
  EXPECT_EQ(fake.frames_searched, (std::set<int>{0}));
}

TEST(SearchSchedule, ResetForgetsTheLastSearch) {
  FakeDetector fake;
  urgr::Recognizer recognizer(everyNth(4), wrap(fake));
  recognizer.recognize(numberedFrame(0));
  recognizer.recognize(numberedFrame(1));
  recognizer.reset();
  EXPECT_EQ(recognizer.recognize(numberedFrame(2)).search_age_frames, 0);
  EXPECT_EQ(fake.frames_searched, (std::set<int>{0, 2}));
}

TEST(SearchSchedule, DetectEveryWithTheRealDetectorPredictsTheDemoUserBetweenSearches) {
  urgr::RecognizerConfig config = everyNth(3);
  config.detector_model = URGR_SOURCE_DIR "/models/person_detector.onnx";
  urgr::Recognizer recognizer(config);
  int predicted_with_user = 0;
  for (int i = 100; i < 112; ++i) {
    char name[64];
    std::snprintf(name, sizeof name, "/test/fixtures/demo/frames/frame_%05d.jpg", i);
    const cv::Mat frame = cv::imread(std::string(URGR_SOURCE_DIR) + name, cv::IMREAD_COLOR);
    ASSERT_FALSE(frame.empty()) << name;
    const urgr::Recognition r = recognizer.recognize(frame);
    EXPECT_EQ(r.search_age_frames, (i - 100) % 3) << name;
    if (r.search_age_frames > 0) {
      EXPECT_TRUE(r.search_regions.empty()) << name;
      predicted_with_user += r.user_found();
    }
  }
  EXPECT_GE(predicted_with_user, 6) << "the demo user should be predicted on most frames between searches";
}

// `base` shifted `dx` px to the right (the picture's left edge repeated): a user walking.
cv::Mat walked(const cv::Mat& base, float dx) {
  cv::Mat frame;
  const cv::Mat shift = (cv::Mat_<double>(2, 3) << 1, 0, dx, 0, 1, 0);
  cv::warpAffine(base, frame, shift, base.size(), cv::INTER_LINEAR, cv::BORDER_REPLICATE);
  return frame;
}

// The demo user (8 m, ~125 px tall) made to walk 3 px a frame to the right (the frame shifted), searched
// every 6th frame: with follow_pose the box on the frames between is carried by the shipped pose net's
// keypoints of that frame itself (read on the box from the frame before, then fitted again), so it
// stays on the user; carried by the frame before's pose it was 2.8-5.3 px behind, held up to 15 px.
TEST(SearchSchedule, WithFollowPoseTheBoxFollowsAWalkingUserBetweenSearches) {
  urgr::RecognizerConfig config = everyNth(6, false);
  config.detector_model = URGR_SOURCE_DIR "/models/person_detector.onnx";
  config.pose_model = URGR_SOURCE_DIR "/models/pose_estimator.onnx";
  config.search.follow_pose = true;
  urgr::Recognizer recognizer(config);
  const cv::Mat base = cv::imread(URGR_SOURCE_DIR "/test/fixtures/demo/frames/frame_00100.jpg", cv::IMREAD_COLOR);
  ASSERT_FALSE(base.empty());
  constexpr float kWalk = 3.0f;
  float searched_x = 0;
  int followed = 0;
  for (int n = 0; n < 18; ++n) {
    SCOPED_TRACE("frame " + std::to_string(n));
    const urgr::Recognition r = recognizer.recognize(walked(base, kWalk * n));
    ASSERT_TRUE(r.user_found());
    const cv::Rect2f& box = r.persons[static_cast<std::size_t>(r.user)].box;
    if (r.search_age_frames == 0) {
      searched_x = box.x - kWalk * n;  // where the search puts the unshifted user
      EXPECT_FALSE(r.user_followed);
      continue;
    }
    EXPECT_TRUE(r.user_followed);
    if (r.search_age_frames >= 2) {
      ++followed;
      EXPECT_NEAR(box.x, searched_x + kWalk * n, 2.5) << "where the walking user is on this frame";
    }
  }
  EXPECT_EQ(followed, 12);
}

// The same walking user with the asynchronous search (as the realtime overlay runs it): a frame that
// the pose follows is located with the newest search's box carried to that frame's own pose, so the
// box is where the user is on that frame, whichever earlier frame the search ran on.
TEST(AsyncSearch, WithFollowPoseTheBoxIsWhereAWalkingUserIsOnEachFrame) {
  urgr::RecognizerConfig config = everyNth(6, false);
  config.detector_model = URGR_SOURCE_DIR "/models/person_detector.onnx";
  config.pose_model = URGR_SOURCE_DIR "/models/pose_estimator.onnx";
  config.search.follow_pose = true;
  config.search.asynchronous = true;
  const cv::Mat base = cv::imread(URGR_SOURCE_DIR "/test/fixtures/demo/frames/frame_00100.jpg", cv::IMREAD_COLOR);
  ASSERT_FALSE(base.empty());
  constexpr float kWalk = 3.0f;
  std::vector<urgr::PipelinedResult> delivered;
  {
    urgr::PipelinedRecognizer pipelined(config, [&](urgr::PipelinedResult&& r) { delivered.push_back(std::move(r)); });
    for (int n = 0; n < 30; ++n) {
      pipelined.submit(walked(base, kWalk * n));
      std::this_thread::sleep_for(std::chrono::milliseconds(40));
    }
    pipelined.flush();
  }
  ASSERT_EQ(delivered.size(), 30u);
  int searches = 0, followed = 0;
  float searched_x = 0;  // where the newest search put the unshifted user
  double total_off = 0;
  for (std::size_t n = 0; n < delivered.size(); ++n) {
    SCOPED_TRACE("frame " + std::to_string(n));
    ASSERT_TRUE(delivered[n].ok()) << delivered[n].error;
    const urgr::Recognition& r = delivered[n].get();
    if (!r.user_found()) continue;
    const float x = r.persons[static_cast<std::size_t>(r.user)].box.x;
    const float n_walked = kWalk * static_cast<float>(n);
    if (!r.user_followed) {
      // The first frame located with a new search: its box as the search found it, on its own frame.
      searched_x = x - kWalk * static_cast<float>(static_cast<int>(n) - r.search_age_frames);
      ++searches;
      continue;
    }
    ++followed;
    const double off = x - (searched_x + n_walked);
    total_off += std::abs(off);
    EXPECT_LE(std::abs(off), 3.5) << "where the walking user is on this frame, not on an earlier one";
  }
  EXPECT_GE(searches, 2) << "the search should have run more than once";
  ASSERT_GE(followed, 10) << "most frames between searches follow the pose";
  // Carried by the pose of the frame before, the box is a frame's walk (3 px) behind on average.
  EXPECT_LE(total_off / followed, 1.5) << "mean distance from where the user is, over " << followed << " frames";
}

TEST(SearchSchedule, AUserMissedIsHandedOverAfterMaxMissedFramesWhateverTheSearchRate) {
  const cv::Rect2f user(100, 200, 40, 100), bystander(400, 200, 40, 100);
  bool user_visible = true;
  urgr::PersonFinderOptions options;
  options.max_missed = 8;
  urgr::PersonFinder finder(
      [&](const cv::Mat&, const cv::Rect& region, float) {
        std::vector<urgr::PersonDetection> out;
        if (user_visible && (cv::Rect2f(region) & user).area() >= user.area() * 0.999f) out.push_back({user, 0.9f});
        if ((cv::Rect2f(region) & bystander).area() >= bystander.area() * 0.999f) out.push_back({bystander, 0.6f});
        return out;
      },
      options);
  const cv::Mat frame = numberedFrame(0);
  const int user_id = finder.find(frame).user_id;
  user_visible = false;
  // Searches 3 frames apart: missed 3, 6, 9 frames; the user's identity ends after 9 > 8 frames.
  EXPECT_EQ(finder.find(frame, 3).user_id, user_id);
  EXPECT_EQ(finder.find(frame, 3).user_id, user_id);
  const urgr::FoundPeople handed_over = finder.find(frame, 3);
  EXPECT_NE(handed_over.user_id, user_id) << "counted per search, the lost user would hold on for 27 frames";
  ASSERT_GE(handed_over.user, 0);
  EXPECT_EQ(handed_over.persons[static_cast<std::size_t>(handed_over.user)].box, bystander);
  EXPECT_THROW(finder.find(frame, 0), urgr::Error);
}

TEST(SearchSchedule, APredictedBoxThatLeavesTheFrameIsNoUser) {
  urgr::FoundPeople searched;
  searched.frame = kFrame;
  searched.persons.push_back({3, cv::Rect2f(600, 200, 30, 80), 0.9f, 4, {10, 0}});
  searched.user = 0;
  searched.user_id = 3;
  const urgr::FoundPeople soon = urgr::predictFound(searched, 2, true);
  ASSERT_EQ(soon.user, 0);
  EXPECT_EQ(soon.persons[0].box, cv::Rect2f(620, 200, 30, 80));
  EXPECT_EQ(soon.frames_since_search, 2);
  const urgr::FoundPeople gone = urgr::predictFound(searched, 5, true);
  EXPECT_EQ(gone.user, -1) << "walked out of the picture";
  EXPECT_TRUE(gone.persons.empty());
  EXPECT_EQ(gone.user_id, 3);
  EXPECT_EQ(urgr::predictFound(searched, 5, false).persons[0].box, searched.persons[0].box);
}

// ---------------------------------------------------------------- asynchronous search

// The fake search: the person of personOn(), seen by the track as moving kStep px per frame.
// `hold` blocks the search of the frames it names until release(); `fail` makes a search throw;
// `lose` returns the person without being the user (the user's track lost).
struct FakeSearch {
  std::mutex mutex;
  std::condition_variable changed;     // hold changed
  std::condition_variable waitCalled;  // calls grew
  std::set<int> hold, fail, lose;
  std::chrono::milliseconds duration{0};
  std::vector<std::pair<int, int>> calls;  // (frame, frames_since_last_search)

  urgr::FoundPeople operator()(const cv::Mat& bgr, int frames_since_last_search) {
    const int n = frameNumber(bgr);
    {
      std::unique_lock<std::mutex> lock(mutex);
      calls.push_back({n, frames_since_last_search});
      waitCalled.notify_all();
      changed.wait(lock, [&] { return !hold.count(n); });
    }
    std::this_thread::sleep_for(duration);
    if (fail.count(n)) throw urgr::Error("detector fell over");
    urgr::FoundPeople found;
    found.frame = bgr.size();
    found.persons.push_back({0, personOn(n), 0.9f, 5, {kStep, 0}});
    found.user = lose.count(n) ? -1 : 0;
    found.user_id = lose.count(n) ? -1 : 0;
    found.people_seen = 1;
    return found;
  }
  void setHold(std::set<int> frames) {
    {
      std::lock_guard<std::mutex> lock(mutex);
      hold = std::move(frames);
    }
    changed.notify_all();
  }
  void release() { setHold({}); }
  /// Waits (up to 10 s) until the search has been called `count` times: a held search has then
  /// really taken its frame, and frames submitted after this are the ones that wait behind it.
  void awaitCalls(std::size_t count) {
    std::unique_lock<std::mutex> lock(mutex);
    const bool called = waitCalled.wait_for(lock, std::chrono::seconds(10), [&] { return calls.size() >= count; });
    ASSERT_TRUE(called) << "the search was called " << calls.size() << " times, expected " << count;
  }
};

urgr::PersonSearchSchedule asyncSchedule(double max_age_s, int detect_every) {
  urgr::PersonSearchSchedule schedule;
  schedule.asynchronous = true;
  schedule.max_age_s = max_age_s;
  schedule.detect_every = detect_every;
  return schedule;
}

struct AsyncRig {
  explicit AsyncRig(double max_age_s = 0.5) : AsyncRig(max_age_s, [](urgr::Recognizer::Located l) { return l.result; }) {}
  AsyncRig(double max_age_s, urgr::PipelinedRecognizer::NetStage nets) {
    urgr::PersonSearchSchedule schedule = asyncSchedule(max_age_s, 1);
    schedule.predict_motion = true;  // the fake person moves; the boxes must follow
    pipeline = std::make_unique<urgr::PipelinedRecognizer>(
        [this](const cv::Mat& bgr, int since) { return search(bgr, since); },
        [this](const cv::Mat& bgr, const urgr::CameraIntrinsics* camera, const urgr::FoundPeople& people) {
          return crop.locateFound(bgr, camera, people);
        },
        std::move(nets), schedule, [this](urgr::PipelinedResult&& r) {
          std::lock_guard<std::mutex> lock(mutex);
          delivered.push_back(std::move(r));
        });
  }
  ~AsyncRig() { search.release(); }  // a test that failed with a search held must still end
  /// Waits (up to 10 s) until `count` searches have completed.
  void awaitSearches(std::uint64_t count) {
    const auto deadline = Clock::now() + std::chrono::seconds(10);
    while (pipeline->searchStats()->searched < count && Clock::now() < deadline) {
      std::this_thread::sleep_for(std::chrono::milliseconds(1));
    }
    ASSERT_GE(pipeline->searchStats()->searched, count) << "the search never completed";
  }
  const urgr::PipelinedResult& result(std::size_t sequence) {
    pipeline->flush();
    std::lock_guard<std::mutex> lock(mutex);
    return delivered.at(sequence);
  }
  /// Submits `frame` from another thread while a held search runs, then releases the search: whether the
  /// submit had to wait for it (given up after 5 s).
  bool submitWaitedForTheHeldSearch(const cv::Mat& frame) {
    auto submitted = std::async(std::launch::async, [&] { pipeline->submit(frame); });
    const bool waited = submitted.wait_for(std::chrono::seconds(5)) != std::future_status::ready;
    search.release();
    submitted.get();
    return waited;
  }
  const urgr::Recognition& recognition(std::size_t sequence) {
    const urgr::PipelinedResult& r = result(sequence);
    EXPECT_TRUE(r.ok()) << r.error;
    return r.recognition;
  }

  FakeSearch search;
  urgr::Recognizer crop{urgr::RecognizerConfig{}};  // no models: locateFound() places the people only
  std::mutex mutex;
  std::vector<urgr::PipelinedResult> delivered;
  std::unique_ptr<urgr::PipelinedRecognizer> pipeline;  // last: stopped before the rest goes
};

TEST(AsyncSearch, EveryFrameGetsOneResultInOrderWithTheNewestSearchPredictedToIt) {
  AsyncRig rig;
  rig.search.duration = std::chrono::milliseconds(40);
  const int frames = 40;
  for (int n = 0; n < frames; ++n) {
    rig.pipeline->submit(numberedFrame(n), nullptr, 500 + n);
    std::this_thread::sleep_for(std::chrono::milliseconds(8));
  }
  rig.pipeline->flush();
  ASSERT_EQ(rig.delivered.size(), static_cast<std::size_t>(frames));
  int with_user = 0;
  for (int n = 0; n < frames; ++n) {
    SCOPED_TRACE("frame " + std::to_string(n));
    const urgr::PipelinedResult& r = rig.delivered[static_cast<std::size_t>(n)];
    EXPECT_EQ(r.sequence, static_cast<std::uint64_t>(n));
    EXPECT_EQ(r.tag, static_cast<std::uint64_t>(500 + n));
    ASSERT_TRUE(r.ok()) << r.error;
    const urgr::Recognition& rec = r.recognition;
    if (!rec.user_found()) continue;
    ++with_user;
    EXPECT_FALSE(rec.search_stale);
    if (n == 0) {
      EXPECT_EQ(rec.search_age_frames, 0) << "the first frame waits for its own search: there is no other";
    } else {
      EXPECT_GE(rec.search_age_frames, 1) << "a frame is located before its own search could end";
    }
    // Constant velocity: the newest search's box moved by its age lands on this frame's person.
    EXPECT_NEAR(rec.persons[static_cast<std::size_t>(rec.user)].box.x, personOn(n).x, 1e-3);
    EXPECT_LE(rec.search_age_ms, 500.0);
  }
  EXPECT_EQ(with_user, frames) << "40 ms searches are never older than the 0.5 s limit";
  const auto stats = rig.pipeline->searchStats();
  ASSERT_TRUE(stats);
  EXPECT_EQ(stats->offered, static_cast<std::uint64_t>(frames));
  // The search learns how many frames passed since the one it searched before.
  std::lock_guard<std::mutex> lock(rig.search.mutex);
  for (std::size_t c = 1; c < rig.search.calls.size(); ++c) {
    EXPECT_EQ(rig.search.calls[c].second, rig.search.calls[c].first - rig.search.calls[c - 1].first);
  }
}

TEST(AsyncSearch, FramesWaitingForTheSearchAreDroppedOnlyTheNewestIsSearched) {
  AsyncRig rig;
  rig.search.setHold({1});
  rig.pipeline->submit(numberedFrame(0));
  rig.pipeline->submit(numberedFrame(1));
  // Otherwise frame 2 can arrive before the search thread took frame 1, and frame 1 is the one dropped.
  rig.search.awaitCalls(2);
  for (int n = 2; n < 10; ++n) rig.pipeline->submit(numberedFrame(n));  // 2..9 arrive while 1 is searched
  rig.search.release();
  rig.awaitSearches(3);
  std::lock_guard<std::mutex> lock(rig.search.mutex);
  ASSERT_EQ(rig.search.calls.size(), 3u);
  EXPECT_EQ(rig.search.calls[1].first, 1);
  EXPECT_EQ(rig.search.calls[2], std::make_pair(9, 8)) << "2..8 must be dropped, never queued";
}

TEST(AsyncSearch, ABoxOlderThanTheLimitIsNeverUsedTheFrameHasNoUser) {
  AsyncRig rig(0.25);
  const auto expectNoUser = [&](std::size_t sequence, const char* why) {
    const urgr::Recognition& r = rig.recognition(sequence);
    EXPECT_FALSE(r.user_found()) << why;
    EXPECT_TRUE(r.persons.empty()) << why;
    EXPECT_TRUE(r.search_stale) << why;
    EXPECT_GT(r.search_age_ms, 250.0) << why;
    EXPECT_FALSE(r.classified) << why;
    EXPECT_EQ(r.scores.gesture, urgr::Gesture::None) << why;
  };
  rig.search.setHold({1});
  rig.pipeline->submit(numberedFrame(0));  // its own search: there is no other
  rig.pipeline->submit(numberedFrame(1));  // located with frame 0's search; its own search is held
  std::this_thread::sleep_for(std::chrono::milliseconds(400));
  rig.pipeline->submit(numberedFrame(2));
  EXPECT_TRUE(rig.recognition(1).user_found());
  EXPECT_FALSE(rig.recognition(1).search_stale);
  expectNoUser(2, "the newest search (frame 0's) is 400 ms old while the next one still runs");

  // A search that ends late is as old as the frame it searched.
  rig.search.setHold({2});  // frame 1's search ends, frame 2's (waiting) is held
  rig.awaitSearches(2);
  rig.pipeline->submit(numberedFrame(3));
  expectNoUser(3, "frame 1's search has just ended, but frame 1 is 400 ms old");

  rig.search.release();
  rig.awaitSearches(3);
  for (const auto& r : rig.delivered) {
    if (r.ok() && r.recognition.user_found()) {
      EXPECT_LE(r.recognition.search_age_ms, 250.0) << "frame " << r.sequence;
    }
  }
}

TEST(AsyncSearch, ACameraSlowerThanTheLimitGetsEachFrameItsOwnSearch) {
  AsyncRig rig(0.1);
  for (int n = 0; n < 4; ++n) {
    rig.pipeline->submit(numberedFrame(n));
    std::this_thread::sleep_for(std::chrono::milliseconds(200));  // the search is idle long before
  }
  for (std::size_t n = 0; n < 4; ++n) {
    const urgr::Recognition& r = rig.recognition(n);
    EXPECT_TRUE(r.user_found()) << "frame " << n;
    EXPECT_EQ(r.search_age_frames, 0) << "frame " << n << ": the previous frame's search is 200 ms old";
    EXPECT_FALSE(r.search_stale) << "frame " << n;
  }
}

TEST(AsyncSearch, AUserTheNewestSearchLostIsNotPredicted) {
  AsyncRig rig;
  rig.search.lose = {1};
  rig.pipeline->submit(numberedFrame(0));
  rig.awaitSearches(1);
  rig.pipeline->submit(numberedFrame(1));
  rig.awaitSearches(2);
  rig.pipeline->submit(numberedFrame(2));
  EXPECT_TRUE(rig.recognition(1).user_found());
  const urgr::Recognition& lost = rig.recognition(2);
  EXPECT_FALSE(lost.user_found());
  EXPECT_FALSE(lost.search_stale) << "the search is fresh, it just did not see the user";
  EXPECT_EQ(lost.persons.size(), 1u) << "the person it saw is still reported";
}

TEST(AsyncSearch, AFailingSearchIsTheErrorOfTheNextFrameOrOfItsOwnFrame) {
  AsyncRig rig;
  rig.search.fail = {1, 3};
  rig.pipeline->submit(numberedFrame(0));
  rig.pipeline->submit(numberedFrame(1));  // located with frame 0's search; its own search throws
  rig.awaitSearches(2);
  rig.pipeline->submit(numberedFrame(2));  // the failure's frame: not offered to the search
  rig.pipeline->submit(numberedFrame(3));  // nothing usable, the search idle: its own search, which throws
  rig.pipeline->submit(numberedFrame(4));  // the same, and this one succeeds
  EXPECT_TRUE(rig.recognition(1).user_found());
  const urgr::PipelinedResult& failed = rig.result(2);
  ASSERT_FALSE(failed.ok());
  EXPECT_NE(failed.error.find("person search on frame 1 failed: detector fell over"), std::string::npos) << failed.error;
  const urgr::PipelinedResult& own_failure = rig.result(3);
  ASSERT_FALSE(own_failure.ok());
  EXPECT_NE(own_failure.error.find("person search on frame 3 failed"), std::string::npos) << own_failure.error;
  const urgr::Recognition& after = rig.recognition(4);
  EXPECT_TRUE(after.user_found());
  EXPECT_EQ(after.search_age_frames, 0);
  EXPECT_EQ(rig.pipeline->searchStats()->failed, 2u);
  std::lock_guard<std::mutex> lock(rig.search.mutex);
  ASSERT_EQ(rig.search.calls.size(), 4u);
  EXPECT_EQ(rig.search.calls[2], std::make_pair(3, 2)) << "frame 2 (the failure's) was not searched";
  EXPECT_EQ(rig.search.calls[3].first, 4);
}

TEST(AsyncSearch, BadFramesAreTheirOwnErrorsAndNeverReachTheSearch) {
  AsyncRig rig;
  rig.pipeline->submit(cv::Mat());
  rig.pipeline->submit(cv::Mat(120, 160, CV_8UC1, cv::Scalar(7)));
  rig.pipeline->submit(numberedFrame(0));
  rig.pipeline->flush();
  ASSERT_EQ(rig.delivered.size(), 3u);
  EXPECT_NE(rig.delivered[0].error.find("empty frame"), std::string::npos) << rig.delivered[0].error;
  EXPECT_NE(rig.delivered[1].error.find("8-bit 3-channel"), std::string::npos) << rig.delivered[1].error;
  EXPECT_TRUE(rig.delivered[2].ok());
  EXPECT_EQ(rig.pipeline->searchStats()->offered, 1u);
}

TEST(AsyncSearch, ShutdownWithFramesInFlightDeliversEveryFrameAndStopsTheSearch) {
  std::vector<urgr::PipelinedResult> delivered;
  const auto start = Clock::now();
  {
    AsyncRig rig(0.5, [](urgr::Recognizer::Located located) {
      std::this_thread::sleep_for(std::chrono::milliseconds(20));
      return located.result;
    });
    rig.search.duration = std::chrono::milliseconds(150);
    for (int n = 0; n < 8; ++n) rig.pipeline->submit(numberedFrame(n), nullptr, n);
    rig.pipeline.reset();  // no flush(): a search and nets are running
    delivered = std::move(rig.delivered);
  }
  const double elapsed = std::chrono::duration<double, std::milli>(Clock::now() - start).count();
  ASSERT_EQ(delivered.size(), 8u);
  for (std::size_t n = 0; n < delivered.size(); ++n) EXPECT_EQ(delivered[n].tag, n);
  EXPECT_LT(elapsed, 2000.0) << "shutdown waits for one search and the queued nets, nothing more";
}

// A cut: the search running when it comes saw the other picture. Its result is never used, and the cut
// frame does not wait for it (the camera's frames would stall behind it): the frames until the cut
// frame's own search ends have no user, and that search starts a new sequence.
TEST(AsyncSearch, ASceneCutUsesNoSearchOfThePictureBeforeAndDoesNotWait) {
  AsyncRig rig;
  rig.search.setHold({1});
  rig.pipeline->submit(numberedFrame(0));  // the first frame: its own search
  rig.pipeline->submit(numberedFrame(1));  // offered; its search is held
  rig.search.awaitCalls(2);
  EXPECT_FALSE(rig.submitWaitedForTheHeldSearch(numberedFrame(2, kFrame, 200))) << "the cut frame waited for the search of the picture before";
  const urgr::Recognition cut = rig.recognition(2);
  EXPECT_TRUE(cut.scene_cut);
  EXPECT_FALSE(cut.user_found()) << "no box of the picture before the cut";
  rig.awaitSearches(3);  // frame 1's (not to be used), then the cut frame's
  rig.pipeline->submit(numberedFrame(3, kFrame, 200));
  const urgr::Recognition after = rig.recognition(3);
  EXPECT_FALSE(after.scene_cut);
  ASSERT_TRUE(after.user_found());
  EXPECT_EQ(after.search_age_frames, 1) << "placed by the cut frame's search";
  std::lock_guard<std::mutex> lock(rig.search.mutex);
  ASSERT_GE(rig.search.calls.size(), 3u);
  EXPECT_EQ(rig.search.calls[2].first, 2);
  EXPECT_EQ(rig.search.calls[2].second, 1) << "the cut starts a new sequence of searches";
}

// A cut while the search is idle: the cut frame is offered to the search and answered at once, without
// a user, rather than wait for its own search as the first frame does (waiting, the camera's next frames
// were dropped at the subscriber: ~3 of every looped demo clip's cuts in the live graph).
TEST(AsyncSearch, ASceneCutWithTheSearchIdleDoesNotWaitForItsOwnSearch) {
  AsyncRig rig;
  rig.search.setHold({2});
  rig.pipeline->submit(numberedFrame(0));  // the first frame waits for its own search
  ASSERT_TRUE(rig.recognition(0).user_found());
  rig.awaitSearches(1);
  EXPECT_FALSE(rig.submitWaitedForTheHeldSearch(numberedFrame(2, kFrame, 200))) << "the cut frame waited for its own search";
  const urgr::Recognition cut = rig.recognition(1);
  EXPECT_TRUE(cut.scene_cut);
  EXPECT_FALSE(cut.user_found()) << "no box of the picture before the cut";
  rig.awaitSearches(2);
  rig.pipeline->submit(numberedFrame(3, kFrame, 200));
  const urgr::Recognition after = rig.recognition(2);
  ASSERT_TRUE(after.user_found()) << "the cut frame's search places the new scene's user";
  EXPECT_EQ(after.search_age_frames, 1);
}

// The people are forgotten on the search thread, right before the search of the frame offered with
// forget_first, or of the newer frame that replaced it while waiting.
TEST(AsyncSearch, ForgetFirstRunsBeforeThatFramesSearchAndOutlivesADroppedFrame) {
  std::mutex mutex;
  std::vector<std::string> events;
  std::promise<void> go, started;
  std::shared_future<void> released = go.get_future().share();
  urgr::AsyncPersonSearch search(
      [&](const cv::Mat& bgr, int since) {
        const int n = frameNumber(bgr);
        if (n == 0) {
          started.set_value();
          released.wait();
        }
        std::lock_guard<std::mutex> lock(mutex);
        events.push_back("search " + std::to_string(n) + " since " + std::to_string(since));
        return urgr::FoundPeople{};
      },
      0,
      [&] {
        std::lock_guard<std::mutex> lock(mutex);
        events.push_back("forget");
      });
  search.offer(numberedFrame(0), 0, Clock::now());
  started.get_future().wait();  // frame 0 taken: the next offers wait behind it
  search.offer(numberedFrame(1), 1, Clock::now(), true);
  search.offer(numberedFrame(2), 2, Clock::now());  // frame 1 is dropped; its request is not
  go.set_value();
  search.waitIdle();
  std::lock_guard<std::mutex> lock(mutex);
  EXPECT_EQ(events, (std::vector<std::string>{"search 0 since 1", "forget", "search 2 since 1"}));
}

TEST(AsyncSearch, ResetForgetsEverySearch) {
  AsyncRig rig;
  rig.pipeline->submit(numberedFrame(0));
  rig.pipeline->submit(numberedFrame(1));  // located with frame 0's search
  EXPECT_EQ(rig.recognition(1).search_age_frames, 1);
  rig.pipeline->reset();
  rig.pipeline->submit(numberedFrame(2));
  EXPECT_EQ(rig.recognition(2).search_age_frames, 0) << "a search of before reset() must not place the user";
}

// detect_every 5 with the asynchronous search: while it has the user, frames offered to the search every
// 5th only; and with
// follow_pose the user's box between searches follows the pose (here a fake one: the person where
// personOn() puts them, set after locateFound, so the box is not fitted again to the frame's own pose)
// one frame behind, where the held box would stay at the search's frame.
TEST(AsyncSearch, DetectEveryOffersEveryNthFrameAndFollowPoseCarriesTheBox) {
  FakeSearch search;
  urgr::Recognizer crop{urgr::RecognizerConfig{}};
  std::vector<urgr::PipelinedResult> delivered;
  urgr::PersonSearchSchedule schedule = asyncSchedule(10.0, 5);
  schedule.follow_pose = true;  // predict_motion stays off: the follower alone moves the box
  {
    urgr::PipelinedRecognizer pipeline(
        [&](const cv::Mat& bgr, int since) { return search(bgr, since); },
        [&](const cv::Mat& bgr, const urgr::CameraIntrinsics* camera, const urgr::FoundPeople& people) {
          urgr::Recognizer::Located located = crop.locateFound(bgr, camera, people);
          located.result.pose = urgr_test::standingPose(personOn(frameNumber(bgr)));
          return located;
        },
        [](urgr::Recognizer::Located l) { return l.result; }, schedule,
        [&](urgr::PipelinedResult&& r) { delivered.push_back(std::move(r)); });
    for (int n = 0; n < 40; ++n) {
      pipeline.submit(numberedFrame(n));
      std::this_thread::sleep_for(std::chrono::milliseconds(5));
    }
    pipeline.flush();
  }
  {
    std::lock_guard<std::mutex> lock(search.mutex);
    ASSERT_GE(search.calls.size(), 4u);
    for (const auto& [frame, since] : search.calls) EXPECT_EQ(frame % 5, 0) << "frame " << frame << " was offered";
  }
  ASSERT_EQ(delivered.size(), 40u);
  int followed = 0;
  for (int n = 0; n < 40; ++n) {
    SCOPED_TRACE("frame " + std::to_string(n));
    ASSERT_TRUE(delivered[static_cast<std::size_t>(n)].ok());
    const urgr::Recognition& r = delivered[static_cast<std::size_t>(n)].recognition;
    if (!r.user_found() || !r.user_followed) continue;
    ++followed;
    EXPECT_NEAR(r.persons[static_cast<std::size_t>(r.user)].box.x, personOn(n - 1).x, 1e-3);
  }
  EXPECT_GE(followed, 20) << "most frames between searches follow the pose";
}

// detect_every far longer than max_age: the search is still offered in time for it to end (taking as
// long as the last one, with a margin) before the newest search is too old to use, so the user is
// never dropped for age. Searches of 100 ms, max_age 1 s, frames every 10 ms for 2.5 s.
TEST(AsyncSearch, TheNextSearchIsOfferedBeforeTheNewestIsTooOld) {
  FakeSearch search;
  search.duration = std::chrono::milliseconds(100);
  urgr::Recognizer crop{urgr::RecognizerConfig{}};
  std::vector<urgr::PipelinedResult> delivered;
  urgr::PersonSearchSchedule schedule = asyncSchedule(1.0, 1000);
  schedule.predict_motion = true;
  {
    urgr::PipelinedRecognizer pipeline(
        [&](const cv::Mat& bgr, int since) { return search(bgr, since); },
        [&](const cv::Mat& bgr, const urgr::CameraIntrinsics* camera, const urgr::FoundPeople& people) {
          return crop.locateFound(bgr, camera, people);
        },
        [](urgr::Recognizer::Located l) { return l.result; }, schedule,
        [&](urgr::PipelinedResult&& r) { delivered.push_back(std::move(r)); });
    const auto start = Clock::now();
    for (int n = 0; n < 250; ++n) {
      std::this_thread::sleep_until(start + std::chrono::milliseconds(10 * n));
      pipeline.submit(numberedFrame(n));
    }
    pipeline.flush();
  }
  ASSERT_EQ(delivered.size(), 250u);
  int stale = 0;
  for (const auto& r : delivered) {
    ASSERT_TRUE(r.ok()) << r.error;
    stale += r.recognition.search_stale;
  }
  EXPECT_LE(stale, 3) << "without offering early, every frame from 1 s on (~150) had no usable search";
  std::lock_guard<std::mutex> lock(search.mutex);
  EXPECT_GE(search.calls.size(), 3u) << "the frame 0 search, then one before each turned 1 s old";
  EXPECT_LE(search.calls.size(), 6u) << "offered early, not on every frame";
}

#ifdef __linux__
// The search thread runs at a lower priority than the thread that submits frames, so the frame's own
// path gets a core first.
TEST(AsyncSearch, TheSearchThreadRunsAtTheNiceValueAsked) {
  std::atomic<int> search_nice{-100};
  urgr::AsyncPersonSearch search(
      [&](const cv::Mat& bgr, int) {
        errno = 0;
        search_nice = getpriority(PRIO_PROCESS, static_cast<id_t>(syscall(SYS_gettid)));
        urgr::FoundPeople found;
        found.frame = bgr.size();
        return found;
      },
      5);
  search.searchAndWait(numberedFrame(0), 0, Clock::now());
  const int own = getpriority(PRIO_PROCESS, static_cast<id_t>(syscall(SYS_gettid)));
  EXPECT_EQ(search_nice.load(), std::min(19, own + 5));
  EXPECT_THROW(urgr::AsyncPersonSearch([](const cv::Mat&, int) { return urgr::FoundPeople{}; }, 20), urgr::Error);
  EXPECT_THROW(urgr::AsyncPersonSearch([](const cv::Mat&, int) { return urgr::FoundPeople{}; }, -1), urgr::Error);
}
#endif

TEST(AsyncSearch, TheRealPipelineLocatesTheDemoUserOnFramesAtCameraRate) {
  urgr::RecognizerConfig config;
  config.detector_model = URGR_SOURCE_DIR "/models/person_detector.onnx";
  config.search.asynchronous = true;
  config.search.max_age_s = 10.0;  // sanitizer builds and a loaded machine search slowly
  std::vector<cv::Mat> frames;
  for (int i = 100; i < 130; ++i) {  // the user at 8 m, standing
    char name[64];
    std::snprintf(name, sizeof name, "/test/fixtures/demo/frames/frame_%05d.jpg", i);
    frames.push_back(cv::imread(std::string(URGR_SOURCE_DIR) + name, cv::IMREAD_COLOR));
    ASSERT_FALSE(frames.back().empty()) << name;
  }
  std::vector<urgr::PipelinedResult> delivered;
  {
    urgr::PipelinedRecognizer pipeline(config, [&](urgr::PipelinedResult&& r) { delivered.push_back(std::move(r)); });
    // Camera pace until three searches have ended (or 20 s: then the checks below fail).
    const auto deadline = Clock::now() + std::chrono::seconds(20);
    for (std::size_t n = 0; pipeline.searchStats()->searched < 3 && Clock::now() < deadline; ++n) {
      pipeline.submit(frames[n % frames.size()]);
      std::this_thread::sleep_for(std::chrono::milliseconds(33));
    }
    pipeline.flush();
    EXPECT_GE(pipeline.searchStats()->searched, 3u);
    EXPECT_EQ(delivered.size(), pipeline.searchStats()->offered) << "one result per frame, every frame searchable";
  }
  std::size_t first_fresh = delivered.size(), with_user = 0;
  for (std::size_t n = 0; n < delivered.size(); ++n) {
    ASSERT_TRUE(delivered[n].ok()) << delivered[n].error;
    const urgr::Recognition& r = delivered[n].recognition;
    EXPECT_EQ(delivered[n].sequence, n);
    if (!r.search_stale && first_fresh == delivered.size()) first_fresh = n;
    if (r.user_found()) {
      ++with_user;
      if (n > 0) {
        EXPECT_GE(r.search_age_frames, 1) << "only the first frame waits for its own search";
      }
    }
  }
  ASSERT_LT(first_fresh, delivered.size()) << "no search ever placed the user";
  EXPECT_GE(2 * with_user, delivered.size() - first_fresh) << "the demo user should be on most frames after the first search";
}

}  // namespace
