#include <cmath>
#include <filesystem>
#include <fstream>
#include <numeric>

#include <gtest/gtest.h>

#include "urgr/error.hpp"
#include "urgr/recognizer.hpp"

namespace {

namespace fs = std::filesystem;

std::string testModel(const char* name) { return std::string(URGR_TEST_MODELS_DIR) + "/" + name; }

cv::Mat noiseImage(int width, int height, int seed) {
  cv::Mat image(height, width, CV_8UC3);
  cv::RNG rng(seed);
  rng.fill(image, cv::RNG::UNIFORM, 0, 256);
  return image;
}

std::string errorOf(const urgr::RecognizerConfig& config) {
  try {
    urgr::Recognizer recognizer(config);
  } catch (const urgr::Error& e) {
    return e.what();
  }
  return "";
}

TEST(Recognizer, WithoutModelsTheWholeFrameIsTheUserAndNothingIsClassified) {
  urgr::Recognizer recognizer(urgr::RecognizerConfig{});
  const auto r = recognizer.recognize(noiseImage(64, 48, 1));
  ASSERT_EQ(r.persons.size(), 1u);
  EXPECT_EQ(r.user, 0);
  EXPECT_EQ(r.persons[0].box, cv::Rect2f(0, 0, 64, 48));
  EXPECT_FALSE(r.classified);
  EXPECT_FALSE(r.enhanced);
  EXPECT_EQ(r.scores.gesture, urgr::Gesture::None);
  EXPECT_TRUE(std::isnan(r.position.range_m));
}

TEST(Recognizer, DescribesEveryStageThatIsOff) {
  urgr::Recognizer recognizer(urgr::RecognizerConfig{});
  const auto lines = recognizer.describeStages();
  int off = 0;
  for (const auto& line : lines) off += line.find("OFF") != std::string::npos;
  EXPECT_EQ(off, 3);
}

TEST(Recognizer, BadFramesThrowAndLeaveTheRecognizerUsable) {
  urgr::Recognizer recognizer(urgr::RecognizerConfig{});
  EXPECT_THROW(recognizer.recognize(cv::Mat()), urgr::Error);
  EXPECT_THROW(recognizer.recognize(cv::Mat(1, 1, CV_8UC3, cv::Scalar(0, 0, 0))), urgr::Error);
  EXPECT_THROW(recognizer.recognize(cv::Mat(48, 64, CV_8UC1, cv::Scalar(0))), urgr::Error);
  EXPECT_THROW(recognizer.recognize(cv::Mat(48, 64, CV_8UC4, cv::Scalar(0))), urgr::Error);
  EXPECT_THROW(recognizer.recognize(cv::Mat(48, 64, CV_16UC3, cv::Scalar(0))), urgr::Error);
  EXPECT_EQ(recognizer.recognize(noiseImage(64, 48, 2)).user, 0);
}

TEST(Recognizer, DistanceComesFromTheCamera) {
  urgr::Recognizer recognizer(urgr::RecognizerConfig{});
  const urgr::CameraIntrinsics camera{500, 500, 31.5, 23.5, 64, 48};
  const auto r = recognizer.recognize(noiseImage(64, 48, 3), &camera);
  EXPECT_NEAR(r.position.range_m, 500 * 1.7 / 48, 1e-6);
  // Without a detector the user is the whole frame, top edge to bottom: how tall they are in it is not
  // known, so the range is only an upper bound (behavior_node never walks toward it).
  EXPECT_TRUE(r.position.range_is_upper_bound);
}

TEST(Recognizer, AUserCutByTheFramesTopEdgeHasOnlyAnUpperBoundRange) {
  // One person box a frame, from a detector function: wholly inside, then reaching the top edge (a
  // near user whose head a low camera cuts off).
  cv::Rect2f box(100, 60, 40, 120);
  urgr::RecognizerConfig config;
  config.finder.tiles_per_frame = 0;
  urgr::Recognizer recognizer(config, [&](const cv::Mat&, const cv::Rect& region, float) {
    std::vector<urgr::PersonDetection> found;
    if ((cv::Rect2f(region) & box).area() >= box.area() * 0.999f) found.push_back({box, 0.9f});
    return found;
  });
  const urgr::CameraIntrinsics camera{500, 500, 159.5, 119.5, 320, 240};
  auto r = recognizer.recognize(noiseImage(320, 240, 4), &camera);
  ASSERT_TRUE(r.user_found());
  EXPECT_NEAR(r.position.range_m, 500 * 1.7 / 120, 0.05);
  EXPECT_FALSE(r.position.range_is_upper_bound);
  recognizer.reset();
  box = cv::Rect2f(100, 0, 40, 170);
  r = recognizer.recognize(noiseImage(320, 240, 5), &camera);
  ASSERT_TRUE(r.user_found());
  EXPECT_TRUE(r.position.range_is_upper_bound);
}

TEST(Recognizer, InvalidConfigurationNamesTheField) {
  urgr::RecognizerConfig config;
  config.detector.score_threshold = 1.5f;
  EXPECT_NE(errorOf(config).find("score_threshold"), std::string::npos);
  config = {};
  config.person_height_m = -1;
  EXPECT_NE(errorOf(config).find("person_height_m"), std::string::npos);
  config = {};
  config.crop_ratio = -3;
  EXPECT_NE(errorOf(config).find("crop_ratio"), std::string::npos);
}

TEST(Recognizer, MissingOrCorruptModelFilesAreNamed) {
  urgr::RecognizerConfig config;
  config.classifier_model = "/nonexistent/gvit.onnx";
  EXPECT_NE(errorOf(config).find("/nonexistent/gvit"), std::string::npos);

  // A sidecar that is fine beside an ONNX file that is garbage.
  const fs::path dir = fs::path(::testing::TempDir()) / "urgr_corrupt_model";
  fs::create_directories(dir);
  fs::copy_file(testModel("gvit.json"), dir / "gvit.json", fs::copy_options::overwrite_existing);
  std::ofstream(dir / "gvit.onnx") << "this is not an onnx file";
  config.classifier_model = (dir / "gvit.onnx").string();
  EXPECT_NE(errorOf(config).find((dir / "gvit.onnx").string()), std::string::npos);

  // An ONNX file whose sidecar is missing.
  fs::remove(dir / "gvit.json");
  fs::copy_file(testModel("gvit.onnx"), dir / "gvit.onnx", fs::copy_options::overwrite_existing);
  EXPECT_NE(errorOf(config).find("gvit.json"), std::string::npos);
}

TEST(Recognizer, ClassifierGivesAProbabilityPerGesture) {
  urgr::RecognizerConfig config;
  config.classifier_model = testModel("gvit.onnx");
  urgr::Recognizer recognizer(config);
  const auto r = recognizer.recognize(noiseImage(120, 160, 4));
  ASSERT_TRUE(r.classified);
  const float sum = std::accumulate(r.scores.probabilities.begin(), r.scores.probabilities.end(), 0.0f);
  EXPECT_NEAR(sum, 1.0f, 1e-4f);
  EXPECT_FLOAT_EQ(r.scores.confidence, r.scores.probabilities[urgr::gestureId(r.scores.gesture)]);
  for (float p : r.scores.probabilities) EXPECT_GE(p, 0.0f);
}

TEST(Recognizer, HqNetRunsOnlyForSmallUsers) {
  urgr::RecognizerConfig config;
  config.hqnet_model = testModel("hqnet.onnx");
  config.classifier_model = testModel("gvit.onnx");
  config.hqnet_max_diagonal_px = 230;
  {
    urgr::Recognizer recognizer(config);
    EXPECT_TRUE(recognizer.recognize(noiseImage(60, 80, 5)).enhanced);     // diagonal 100 px
    EXPECT_FALSE(recognizer.recognize(noiseImage(300, 400, 6)).enhanced);  // diagonal 500 px
  }
  config.hqnet_max_diagonal_px = 0;
  urgr::Recognizer never(config);
  EXPECT_FALSE(never.recognize(noiseImage(60, 80, 7)).enhanced);
}

TEST(Recognizer, HqNetWithNothingToClassifyItsOutputIsNotRun) {
  urgr::RecognizerConfig config;
  config.hqnet_model = testModel("hqnet.onnx");
  urgr::Recognizer recognizer(config);
  const auto r = recognizer.recognize(noiseImage(60, 80, 5));  // diagonal 100 px: small enough for HQ-Net
  EXPECT_FALSE(r.enhanced);
  EXPECT_FALSE(r.classified);
  EXPECT_EQ(r.ms.enhance, 0.0);
  bool said = false;
  for (const auto& line : recognizer.describeStages()) said |= line.find("HQ-Net") == 0 && line.find("not run") != std::string::npos;
  EXPECT_TRUE(said) << "the start-up description must say why HQ-Net is idle";
}

TEST(Recognizer, SameFrameGivesTheSameResult) {
  urgr::RecognizerConfig config;
  config.hqnet_model = testModel("hqnet.onnx");
  config.classifier_model = testModel("gvit.onnx");
  urgr::Recognizer recognizer(config);
  const cv::Mat frame = noiseImage(60, 80, 8);
  const auto a = recognizer.recognize(frame);
  const auto b = recognizer.recognize(frame);
  for (std::size_t i = 0; i < urgr::kGestureCount; ++i) EXPECT_FLOAT_EQ(a.scores.probabilities[i], b.scores.probabilities[i]);
}

}  // namespace
