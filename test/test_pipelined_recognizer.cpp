// PipelinedRecognizer: the same results in the same order as the sequential Recognizer, one
// result per submitted frame whatever a stage throws, and the two stages really overlap. Also the
// smaller detector input of the tracked window that makes the search cheap enough to pipeline.
#include <atomic>
#include <chrono>
#include <condition_variable>
#include <filesystem>
#include <mutex>
#include <thread>

#include <gtest/gtest.h>
#include <opencv2/imgcodecs.hpp>

#include "urgr/perception/async_person_search.hpp"
#include "urgr/perception/model_manifest.hpp"
#include "urgr/common/error.hpp"
#include "urgr/perception/person_detector.hpp"
#include "urgr/perception/person_finder.hpp"
#include "urgr/perception/pipelined_recognizer.hpp"

namespace {

namespace fs = std::filesystem;

const std::string kDetector = URGR_SOURCE_DIR "/models/person_detector.onnx";

urgr::RecognizerConfig fullConfig() {
  urgr::RecognizerConfig config;
  config.detector_model = kDetector;
  config.hqnet_model = URGR_TEST_MODELS_DIR "/hqnet.onnx";
  config.classifier_model = URGR_TEST_MODELS_DIR "/gvit.onnx";
  return config;
}

// Consecutive demo-clip frames [first, end); by default across the clip's cut from 4 m to 8 m: the
// search from scratch, the tracked window, a new identity, HQ-Net (the 8 m user) and its skipping (the
// 4 m user) all take part.
std::vector<cv::Mat> demoFrames(int first = 40, int end = 54) {
  std::vector<cv::Mat> frames;
  for (int i = first; i < end; ++i) {
    char name[64];
    std::snprintf(name, sizeof name, "/test/fixtures/demo/frames/frame_%05d.jpg", i);
    frames.push_back(cv::imread(std::string(URGR_SOURCE_DIR) + name, cv::IMREAD_COLOR));
    EXPECT_FALSE(frames.back().empty()) << name;
  }
  return frames;
}

void expectSameRecognition(const urgr::Recognition& a, const urgr::Recognition& b, std::size_t frame) {
  SCOPED_TRACE("frame " + std::to_string(frame));
  ASSERT_EQ(a.persons.size(), b.persons.size());
  for (std::size_t p = 0; p < a.persons.size(); ++p) {
    EXPECT_EQ(a.persons[p].box, b.persons[p].box);
    EXPECT_EQ(a.persons[p].score, b.persons[p].score);
  }
  EXPECT_EQ(a.user, b.user);
  EXPECT_EQ(a.user_id, b.user_id);
  EXPECT_EQ(a.people_seen, b.people_seen);
  EXPECT_EQ(a.search_regions, b.search_regions);
  EXPECT_EQ(a.crop_region, b.crop_region);
  EXPECT_EQ(a.enhanced, b.enhanced);
  ASSERT_EQ(a.classified, b.classified);
  EXPECT_EQ(a.scores.gesture, b.scores.gesture);
  for (std::size_t k = 0; k < a.scores.probabilities.size(); ++k) {
    EXPECT_NEAR(a.scores.probabilities[k], b.scores.probabilities[k], 1e-5) << "class " << k;
  }
}

TEST(PipelinedRecognizer, SameResultsInTheSameOrderAsTheSequentialRecognizer) {
  const auto frames = demoFrames();
  urgr::RecognizerConfig config = fullConfig();
  urgr::Recognizer sequential(config);
  std::vector<urgr::Recognition> expected;
  for (const auto& frame : frames) expected.push_back(sequential.recognize(frame));

  std::vector<urgr::PipelinedResult> delivered;
  {
    urgr::PipelinedRecognizer pipelined(config, [&](urgr::PipelinedResult&& r) { delivered.push_back(std::move(r)); });
    for (std::size_t i = 0; i < frames.size(); ++i) pipelined.submit(frames[i], nullptr, 1000 + i);
    pipelined.flush();
    EXPECT_EQ(delivered.size(), frames.size()) << "flush() returned before every frame was delivered";
  }
  ASSERT_EQ(delivered.size(), frames.size());
  int users = 0, enhanced = 0, near_unenhanced = 0;
  for (std::size_t i = 0; i < frames.size(); ++i) {
    EXPECT_EQ(delivered[i].sequence, i);
    EXPECT_EQ(delivered[i].tag, 1000 + i);
    ASSERT_TRUE(delivered[i].ok()) << delivered[i].error;
    expectSameRecognition(delivered[i].get(), expected[i], i);
    users += expected[i].user_found();
    enhanced += expected[i].enhanced;
    near_unenhanced += expected[i].classified && !expected[i].enhanced;
  }
  // Otherwise the comparison above would prove little.
  EXPECT_GE(users, 10) << "the detector should find the demo user in most of these frames";
  EXPECT_GT(enhanced, 0) << "no far user went through HQ-Net";
  EXPECT_GT(near_unenhanced, 0) << "no near user skipped HQ-Net";
}

// The shipped models on the node's default schedule (a search every 3rd frame, the user's box followed
// by the pose between searches, whose anchor is each search's pose): every box, pose and gesture must
// be the sequential recognizer's, over the clip's scene cut, in a stretch where the follower carries
// the box, with each frame's buffer gone as soon as it was submitted.
TEST(PipelinedRecognizer, WithThePoseFollowingTheUserGivesTheSequentialResults) {
  urgr::RecognizerConfig config;
  urgr::selectModels(URGR_SOURCE_DIR "/models", {}).applyTo(config);
  ASSERT_FALSE(config.pose_model.empty()) << "the shipped manifest runs the pose";
  config.search.detect_every = 3;
  config.search.follow_pose = true;
  config.finder.tiles_per_frame_tracked = 0;
  const std::vector<cv::Mat> frames = demoFrames(30, 66);
  urgr::Recognizer sequential(config);
  std::vector<urgr::Recognition> expected;
  for (const auto& frame : frames) expected.push_back(sequential.recognize(frame));
  std::vector<urgr::PipelinedResult> delivered;
  {
    urgr::PipelinedRecognizer pipelined(config, [&](urgr::PipelinedResult&& r) { delivered.push_back(std::move(r)); });
    for (const auto& frame : frames) pipelined.submit(frame.clone());  // the caller's buffer gone at once
    pipelined.flush();
  }
  ASSERT_EQ(delivered.size(), frames.size());
  int followed = 0, with_pose = 0;
  for (std::size_t i = 0; i < frames.size(); ++i) {
    ASSERT_TRUE(delivered[i].ok()) << delivered[i].error;
    const urgr::Recognition& got = delivered[i].get();
    expectSameRecognition(got, expected[i], i);
    EXPECT_EQ(got.user_followed, expected[i].user_followed) << "frame " << i;
    ASSERT_EQ(got.pose.keypoints.size(), expected[i].pose.keypoints.size()) << "frame " << i;
    for (std::size_t k = 0; k < got.pose.keypoints.size(); ++k) {
      EXPECT_NEAR(got.pose.keypoints[k].point.x, expected[i].pose.keypoints[k].point.x, 1e-3) << "frame " << i;
      EXPECT_NEAR(got.pose.keypoints[k].point.y, expected[i].pose.keypoints[k].point.y, 1e-3) << "frame " << i;
    }
    EXPECT_EQ(got.hand_region, expected[i].hand_region) << "frame " << i;
    followed += expected[i].user_followed;
    with_pose += !expected[i].pose.empty();
  }
  EXPECT_GE(with_pose, 30) << "the comparison needs the user's pose on most frames";
  EXPECT_GE(followed, 8) << "the follower must have carried the box on some frames, or its anchor went untested";
}

TEST(PipelinedRecognizer, BadFramesGetTheirErrorInTheirPlace) {
  urgr::RecognizerConfig config;  // no detector: the whole frame is the user (cheap)
  config.classifier_model = URGR_TEST_MODELS_DIR "/gvit.onnx";
  std::vector<urgr::PipelinedResult> delivered;
  urgr::PipelinedRecognizer pipelined(config, [&](urgr::PipelinedResult&& r) { delivered.push_back(std::move(r)); });
  const cv::Mat good(120, 160, CV_8UC3, cv::Scalar(20, 120, 200));
  pipelined.submit(good);
  pipelined.submit(cv::Mat());
  pipelined.submit(cv::Mat(120, 160, CV_8UC1, cv::Scalar(7)));
  pipelined.submit(good);
  pipelined.submit(cv::Mat(4, 4, CV_8UC3));
  pipelined.flush();
  ASSERT_EQ(delivered.size(), 5u);
  EXPECT_TRUE(delivered[0].ok());
  EXPECT_TRUE(delivered[0].get().classified);
  EXPECT_NE(delivered[1].error.find("empty frame"), std::string::npos) << delivered[1].error;
  EXPECT_NE(delivered[2].error.find("8-bit 3-channel"), std::string::npos) << delivered[2].error;
  EXPECT_TRUE(delivered[3].ok());
  EXPECT_NE(delivered[4].error.find("min_image_size"), std::string::npos) << delivered[4].error;
  EXPECT_THROW(delivered[1].get(), urgr::Error);
  for (std::size_t i = 0; i < delivered.size(); ++i) EXPECT_EQ(delivered[i].sequence, i);
}

urgr::Recognizer::Located locatedFrame(const cv::Mat& bgr, const urgr::CameraIntrinsics*) {
  urgr::Recognizer::Located located;
  located.crop = bgr;
  located.result.user = 0;
  return located;
}

TEST(PipelinedRecognizer, ANetStageFaultIsAnErrorResultNeverAHangOrALostFrame) {
  std::vector<urgr::PipelinedResult> delivered;
  {
    urgr::PipelinedRecognizer pipelined(
        locatedFrame,
        [](urgr::Recognizer::Located located) {
          const int value = located.crop.at<cv::Vec3b>(0, 0)[0];
          if (value == 2) throw urgr::Error("classifier exploded");
          if (value == 3) CV_Error(cv::Error::StsBadArg, "bad blob");
          if (value == 4) throw std::runtime_error("out of memory");
          return located.result;
        },
        [&](urgr::PipelinedResult&& r) { delivered.push_back(std::move(r)); });
    for (int v = 0; v < 6; ++v) pipelined.submit(cv::Mat(8, 8, CV_8UC3, cv::Scalar::all(v)), nullptr, v);
    // No flush(): the destructor must still deliver every frame in flight.
  }
  ASSERT_EQ(delivered.size(), 6u);
  for (int v = 0; v < 6; ++v) EXPECT_EQ(delivered[v].tag, static_cast<std::uint64_t>(v));
  EXPECT_TRUE(delivered[0].ok() && delivered[1].ok() && delivered[5].ok());
  EXPECT_NE(delivered[2].error.find("classifier exploded"), std::string::npos);
  EXPECT_NE(delivered[3].error.find("bad blob"), std::string::npos) << delivered[3].error;
  EXPECT_NE(delivered[4].error.find("out of memory"), std::string::npos);
  try {
    delivered[3].get();
    ADD_FAILURE() << "get() of a failed frame must throw";
  } catch (const urgr::Error& e) {
    EXPECT_NE(std::string(e.what()).find("frame 3"), std::string::npos) << e.what();
  }
}

TEST(PipelinedRecognizer, AThrowingResultCallbackIsReportedByTheNextCall) {
  int calls = 0;
  urgr::PipelinedRecognizer pipelined(
      locatedFrame, [](urgr::Recognizer::Located located) { return located.result; },
      [&](urgr::PipelinedResult&& r) {
        ++calls;
        if (r.sequence == 1) throw std::runtime_error("publisher gone");
      });
  const cv::Mat frame(8, 8, CV_8UC3, cv::Scalar::all(1));
  pipelined.submit(frame);
  pipelined.submit(frame);
  try {
    pipelined.flush();
    ADD_FAILURE() << "flush() must report the callback failure";
  } catch (const urgr::Error& e) {
    EXPECT_NE(std::string(e.what()).find("publisher gone"), std::string::npos) << e.what();
  }
  pipelined.submit(frame);  // reported once; the pipeline goes on
  pipelined.flush();
  EXPECT_EQ(calls, 3);
}

TEST(PipelinedRecognizer, TheTwoStagesRunAtTheSameTime) {
  // Frame 1's locate stage and frame 0's net stage each wait for the other to have started. A
  // pipeline that ran them one after the other would leave the first waiter to time out. Each sees
  // the other, without any wall-clock bound that a loaded machine could break.
  std::mutex mutex;
  std::condition_variable changed;
  bool locating_1 = false, netting_0 = false;
  bool locate_saw_nets = false, nets_saw_locate = false;
  const auto meet = [&](bool& mine, const bool& other) {
    std::unique_lock<std::mutex> lock(mutex);
    mine = true;
    changed.notify_all();
    return changed.wait_for(lock, std::chrono::seconds(5), [&] { return other; });
  };
  std::atomic<int> delivered{0};
  {
    urgr::PipelinedRecognizer pipelined(
        [&](const cv::Mat& bgr, const urgr::CameraIntrinsics* camera) {
          if (bgr.at<cv::Vec3b>(0, 0)[0] == 1) locate_saw_nets = meet(locating_1, netting_0);
          return locatedFrame(bgr, camera);
        },
        [&](urgr::Recognizer::Located located) {
          if (located.crop.at<cv::Vec3b>(0, 0)[0] == 0) nets_saw_locate = meet(netting_0, locating_1);
          return located.result;
        },
        [&](urgr::PipelinedResult&&) { ++delivered; });
    for (int v = 0; v < 4; ++v) pipelined.submit(cv::Mat(8, 8, CV_8UC3, cv::Scalar::all(v)));
    pipelined.flush();
  }
  EXPECT_EQ(delivered.load(), 4);
  EXPECT_TRUE(locate_saw_nets) << "frame 1 was located while frame 0's nets never ran beside it";
  EXPECT_TRUE(nets_saw_locate) << "frame 0's nets ran while frame 1 was never located beside them";
}

// The search thread's record, which urgr_bench reads for --async: a duration per search and beside it
// that search's gesture-guess time, 0 where no guess ran or the search failed.
TEST(AsyncPersonSearch, KeepsEachSearchsGuessTimeBesideItsDuration) {
  int calls = 0;
  urgr::AsyncPersonSearch search([&](const cv::Mat&, int) {
    ++calls;
    if (calls == 3) throw urgr::Error("detector fault");
    urgr::FoundPeople found;
    if (calls % 2 == 0) {  // the 2nd and 4th searches read people with the guess
      found.people_guessed = 2;
      found.guess_ms = 1.5 * calls;
    }
    return found;
  });
  const cv::Mat frame(48, 64, CV_8UC3, cv::Scalar::all(0));
  for (std::uint64_t n = 1; n <= 4; ++n) search.searchAndWait(frame, n, urgr::AsyncPersonSearch::Clock::now());
  const urgr::AsyncPersonSearch::Stats stats = search.stats();
  ASSERT_EQ(stats.search_ms.size(), 4u);
  EXPECT_EQ(stats.guess_ms, (std::vector<double>{0.0, 3.0, 0.0, 6.0}));
  EXPECT_EQ(stats.failed, 1u);
}

TEST(PersonFinderWindowInput, TheTrackedWindowPassRunsAtTheWindowInputSize) {
  std::vector<std::pair<bool, int>> passes;  // (window-sized region?, input size)
  const cv::Rect2f user(300, 200, 20, 50);
  urgr::PersonFinderOptions options;
  options.window_input_size = 224;
  urgr::PersonFinder finder(
      [&](const cv::Mat&, const cv::Rect& region, float, int input_size) {
        passes.push_back({region.height < 480, input_size});
        std::vector<urgr::PersonDetection> found;
        if ((cv::Rect2f(region) & user).area() >= user.area() * 0.999f) found.push_back({user, 0.9f});
        return found;
      },
      options);
  const cv::Mat frame(480, 640, CV_8UC3, cv::Scalar::all(90));
  finder.find(frame);  // nobody tracked yet: full frame + tiles, all at the detector's own size
  for (const auto& pass : passes) EXPECT_EQ(pass.second, 0);
  passes.clear();
  const auto found = finder.find(frame);  // the user is tracked now: their window joins
  ASSERT_GE(found.user, 0);
  int window_passes = 0;
  for (std::size_t i = 0; i < passes.size(); ++i) {
    const bool is_window = found.regions[i].height == 250;  // 5 x the user's 50 px
    window_passes += is_window;
    EXPECT_EQ(passes[i].second, is_window ? 224 : 0) << "region " << found.regions[i];
  }
  EXPECT_EQ(window_passes, 1);
}

TEST(PersonFinderWindowInput, ANearUsersWholeFramePassKeepsTheDetectorsOwnSize) {
  std::vector<int> sizes;
  const cv::Rect2f user(300, 150, 50, 120);  // window 5 x 120 px > the frame: the frame is the window
  urgr::PersonFinderOptions options;
  options.window_input_size = 224;
  options.tiles_per_frame_tracked = 0;
  urgr::PersonFinder finder(
      [&](const cv::Mat&, const cv::Rect&, float, int input_size) {
        sizes.push_back(input_size);
        return std::vector<urgr::PersonDetection>{{user, 0.9f}};
      },
      options);
  const cv::Mat frame(480, 640, CV_8UC3, cv::Scalar::all(90));
  finder.find(frame);  // frame 0: the full-frame pass finds the user
  for (int f = 1; f < 4; ++f) {
    sizes.clear();
    const auto found = finder.find(frame);
    ASSERT_GE(found.user, 0);
    ASSERT_EQ(found.regions.size(), 1u) << "frame " << f;
    EXPECT_EQ(found.regions[0], cv::Rect(0, 0, 640, 480));
    EXPECT_EQ(sizes, std::vector<int>{0}) << "frame " << f;
  }
}

TEST(PersonFinderWindowInput, SizesTheDetectorSidecarRefusesAreErrorsNamingTheValue) {
  urgr::PersonDetector detector(kDetector, {});
  urgr::PersonFinderOptions options;
  options.window_input_size = 250;  // not a multiple of 32
  try {
    urgr::PersonFinder finder(detector, options);
    ADD_FAILURE() << "window_input_size 250 must be refused";
  } catch (const urgr::Error& e) {
    EXPECT_NE(std::string(e.what()).find("window_input_size"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("250"), std::string::npos) << e.what();
  }
  const cv::Mat frame(480, 640, CV_8UC3, cv::Scalar::all(90));
  EXPECT_THROW(detector.detectIn(frame, cv::Rect(0, 0, 320, 240), 0.3f, 288), urgr::Error) << "not prepared";
  detector.prepareInputSize(288);
  EXPECT_NO_THROW(detector.detectIn(frame, cv::Rect(0, 0, 320, 240), 0.3f, 288));
}

TEST(PersonFinderWindowInput, A320WindowInputStillFindsTheDemoUserAt20Metres) {
  // A far user stays found through a still sequence once the small window input tracks them.
  const fs::path image = fs::path(URGR_SOURCE_DIR) / "test/fixtures/demo/frames/frame_00230.jpg";  // 20 m
  const cv::Mat frame = cv::imread(image.string(), cv::IMREAD_COLOR);
  ASSERT_FALSE(frame.empty()) << image;
  urgr::PersonDetector detector(kDetector, {});
  urgr::PersonFinderOptions options;
  options.window_input_size = 320;  // the documented cheaper window
  urgr::PersonFinder finder(detector, options);
  int found_while_tracked = 0;
  for (int f = 0; f < 8; ++f) {
    const auto found = finder.find(frame);
    if (f >= 2) found_while_tracked += found.user >= 0;  // the window runs from the second frame on
  }
  EXPECT_GE(found_while_tracked, 5) << "the user at 20 m was lost once the smaller window input took over";
}

}  // namespace
