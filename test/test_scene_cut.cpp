// The scene-cut test on real footage and on the rendered demo clip: every cut of the clip is found,
// and no pair of frames in a row is taken for one, whether rendered (gestures, pauses) or real
// (pedestrians walking past a still camera).
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <limits>
#include <set>
#include <string>

#include <gtest/gtest.h>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <opencv2/videoio.hpp>

#include "urgr/common/error.hpp"
#include "urgr/perception/scene_cut.hpp"

namespace {

cv::Mat demoFrame(int n) {
  char name[128];
  std::snprintf(name, sizeof name, "%s/test/fixtures/demo/frames/frame_%05d.jpg", URGR_SOURCE_DIR, n);
  cv::Mat frame = cv::imread(name, cv::IMREAD_COLOR);
  if (frame.empty()) ADD_FAILURE() << "cannot read " << name;
  return frame;
}

TEST(SceneCut, FindsEveryCutOfTheDemoClipAndNothingElse) {
  // The clip changes scene (backdrop and distance) every 48 frames and pose every 3.
  const std::set<int> cuts = {0, 48, 96, 144, 192, 240};
  urgr::SceneCutDetector detector;
  double largest_within = 0, smallest_cut = std::numeric_limits<double>::infinity();
  for (int n = 0; n < 288; ++n) {
    const bool cut = detector.isCut(demoFrame(n));
    EXPECT_EQ(cut, cuts.count(n) == 1) << "frame " << n << ": difference " << detector.lastDifference();
    if (n == 0) continue;
    if (cuts.count(n)) {
      smallest_cut = std::min(smallest_cut, detector.lastDifference());
    } else {
      largest_within = std::max(largest_within, detector.lastDifference());
    }
  }
  // Margins on both sides of the threshold (8 grey levels), so a re-encoded clip keeps its answer.
  EXPECT_LT(largest_within, 4.0);
  EXPECT_GT(smallest_cut, 16.0);
}

TEST(SceneCut, RealPedestriansWalkingPastAStillCameraAreNoCut) {
  const std::string path = std::string(URGR_TEST_IMAGES_DIR) + "/vtest.avi";
  ASSERT_TRUE(std::filesystem::exists(path)) << path << " is missing: test/tools/fetch_test_images.sh copies it";
  cv::VideoCapture video(path);
  urgr::SceneCutDetector detector;
  cv::Mat frame;
  int frames = 0;
  double largest = 0;
  while (video.read(frame)) {
    const bool cut = detector.isCut(frame);
    EXPECT_EQ(cut, frames == 0) << "frame " << frames << ": difference " << detector.lastDifference();
    largest = std::max(largest, detector.lastDifference());
    ++frames;
  }
  EXPECT_GT(frames, 700);
  EXPECT_GT(largest, 0.1) << "people walk in this clip: the difference cannot be nil";
}

TEST(SceneCut, ASizeChangeIsACutAndTheTestCanBeSwitchedOff) {
  urgr::SceneCutDetector detector;
  const cv::Mat a = demoFrame(10);
  EXPECT_TRUE(detector.isCut(a));
  EXPECT_FALSE(detector.isCut(a));
  cv::Mat half;
  cv::resize(a, half, cv::Size(320, 240));
  EXPECT_TRUE(detector.isCut(half)) << "another frame size";
  EXPECT_FALSE(detector.isCut(half));
  detector.reset();
  EXPECT_TRUE(detector.isCut(half)) << "after reset() the next frame is a cut";

  urgr::SceneCutDetector off(0);
  EXPECT_FALSE(off.enabled());
  EXPECT_FALSE(off.isCut(demoFrame(47)));
  EXPECT_FALSE(off.isCut(demoFrame(48)));
}

TEST(SceneCut, GreyFramesWork) {
  urgr::SceneCutDetector detector;
  cv::Mat a, b;
  cv::cvtColor(demoFrame(47), a, cv::COLOR_BGR2GRAY);
  cv::cvtColor(demoFrame(48), b, cv::COLOR_BGR2GRAY);
  detector.isCut(a);
  EXPECT_FALSE(detector.isCut(a));
  EXPECT_TRUE(detector.isCut(b));
}

TEST(SceneCut, FramesItCannotReadAreNoCutAndKeepTheReference) {
  urgr::SceneCutDetector detector;
  const cv::Mat a = demoFrame(47);
  detector.isCut(a);
  EXPECT_FALSE(detector.isCut(cv::Mat()));
  cv::Mat floats;
  a.convertTo(floats, CV_32FC3);
  EXPECT_FALSE(detector.isCut(floats));
  EXPECT_FALSE(detector.isCut(a)) << "the reference is still the last frame it could read";
}

TEST(SceneCut, InvalidThresholdsAreErrorsNamingTheParameter) {
  for (double bad : {-1.0, 256.0, std::nan(""), std::numeric_limits<double>::infinity()}) {
    try {
      urgr::SceneCutDetector detector(bad);
      ADD_FAILURE() << bad << " was accepted";
    } catch (const urgr::Error& e) {
      EXPECT_NE(std::string(e.what()).find("scene_cut_threshold"), std::string::npos) << e.what();
    }
  }
}

}  // namespace
