#include <cmath>
#include <filesystem>
#include <fstream>
#include <map>
#include <numeric>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/videoio.hpp>

#include "urgr/common/error.hpp"
#include "urgr/perception/recognizer.hpp"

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
  EXPECT_EQ(off, 4) << "detector, HQ-Net, gesture classifier, body pose";
}

// The shipped detector and pose net on rendered demo frames (labels in test/fixtures/demo): the pose
// lands on the user, the gesturing arm is the labelled one, arms down read no arm, and hand_from_pose
// centres the hand stage's crop on the pose's hand.
TEST(Recognizer, TheShippedPoseNetReadsTheUsersArm) {
  const std::filesystem::path models = std::filesystem::path(URGR_SOURCE_DIR) / "models";
  const std::filesystem::path frames = std::filesystem::path(URGR_SOURCE_DIR) / "test" / "fixtures" / "demo" / "frames";
  urgr::RecognizerConfig config;
  config.detector_model = (models / "person_detector.onnx").string();
  config.pose_model = (models / "pose_estimator.onnx").string();
  config.hand_locator_model = (models / "hand_locator.onnx").string();
  config.hand_classifier_model = (models / "hand_classifier.onnx").string();
  config.finder.tiles_per_frame = 9;
  urgr::Recognizer recognizer(config);
  // frame -> the labelled arm ("" for none)
  for (const auto& [frame, arm] : std::vector<std::pair<const char*, const char*>>{
           {"frame_00000.jpg", ""}, {"frame_00006.jpg", "right"}, {"frame_00030.jpg", "right"}}) {
    SCOPED_TRACE(frame);
    recognizer.reset();
    const cv::Mat bgr = cv::imread((frames / frame).string(), cv::IMREAD_COLOR);
    ASSERT_FALSE(bgr.empty());
    const urgr::Recognition r = recognizer.recognize(bgr);
    ASSERT_TRUE(r.user_found());
    ASSERT_EQ(r.pose.keypoints.size(), 17u);
    const cv::Rect2f box = r.persons[static_cast<std::size_t>(r.user)].box;
    const urgr::Keypoint* nose = r.pose.find("nose");
    ASSERT_NE(nose, nullptr);
    EXPECT_TRUE(box.contains(nose->point)) << nose->point << " outside the user's box " << box;
    EXPECT_EQ(r.arm, arm);
    EXPECT_GT(r.ms.pose, 0.0);
    EXPECT_FALSE(r.hand_from_pose) << "hand_from_pose is off";
  }
  config.hand_from_pose = true;
  urgr::Recognizer from_pose(config);
  const urgr::Recognition r = from_pose.recognize(cv::imread((frames / "frame_00030.jpg").string(), cv::IMREAD_COLOR));
  ASSERT_EQ(r.arm, "right");
  EXPECT_TRUE(r.hand_from_pose);
  const cv::Point2f wrist = r.pose.find("right_wrist")->point;
  EXPECT_LT(cv::norm(cv::Point2f(r.hand_region.x + r.hand_region.width / 2.0f, r.hand_region.y + r.hand_region.height / 2.0f) - wrist),
            0.6 * r.hand_region.width) << "the hand crop sits at the raised wrist";
  config.pose_model.clear();
  EXPECT_THROW(urgr::Recognizer{config}, urgr::Error) << "hand_from_pose without a pose net";
}

// user_policy gesturing with the shipped pose net, on real people: frame 575 of opencv-doc's vtest.avi
// (test/fixtures/pose/people.json) holds a man waving and two people walking with their arms down.
// Given the waving man as the lowest-scored of the three, the pose's guess makes him the user; the
// highest score would take the woman.
TEST(Recognizer, GesturingPolicyOnThePoseChoosesTheRealPersonWhoWaves) {
  const fs::path fixtures = fs::path(URGR_SOURCE_DIR) / "test" / "fixtures" / "pose";
  std::ifstream in(fixtures / "people.json");
  const nlohmann::json people = nlohmann::json::parse(in);
  const std::string video = people["images"]["vtest"]["path"];
  cv::VideoCapture capture(video);
  ASSERT_TRUE(capture.isOpened()) << video << " missing: install opencv-doc (scripts/install_deps.sh)";
  cv::Mat frame;
  for (int i = 0; i <= 575; ++i) ASSERT_TRUE(capture.read(frame)) << "vtest.avi ended at frame " << i;
  std::map<std::string, cv::Rect2f> boxes;
  for (const auto& p : people["people"]) {
    const auto b = p["box"];
    boxes[p["id"]] = cv::Rect2f(b[0].get<float>(), b[1].get<float>(), b[2].get<float>(), b[3].get<float>());
  }
  const std::vector<urgr::PersonDetection> detections = {{boxes.at("vtest575_woman"), 0.9f},
                                                         {boxes.at("vtest575_red_from_behind"), 0.8f},
                                                         {boxes.at("vtest575_waving"), 0.6f}};
  const auto detect = [&](const cv::Mat&, const cv::Rect& region, float) {
    std::vector<urgr::PersonDetection> inside;
    for (const auto& p : detections) {
      if ((cv::Rect2f(region) & p.box).area() >= p.box.area() * 0.999f) inside.push_back(p);
    }
    return inside;
  };
  urgr::RecognizerConfig config;
  config.pose_model = (fs::path(URGR_SOURCE_DIR) / "models" / "pose_estimator.onnx").string();
  config.finder.tiles_per_frame = 0;
  config.finder.policy = urgr::UserPolicy::HighestScore;
  urgr::Recognition r = urgr::Recognizer(config, detect).recognize(frame);
  ASSERT_GE(r.user, 0);
  EXPECT_EQ(r.persons[static_cast<std::size_t>(r.user)].box, boxes.at("vtest575_woman"));

  config.finder.policy = urgr::UserPolicy::Gesturing;
  urgr::Recognizer gesturing(config, detect);
  r = gesturing.recognize(frame);
  ASSERT_GE(r.user, 0);
  EXPECT_EQ(r.persons[static_cast<std::size_t>(r.user)].box, boxes.at("vtest575_waving"));
  EXPECT_EQ(r.people_guessed, 3);
  EXPECT_NE(r.arm, "") << "the waving man's raised arm (which of his arms the picture does not tell)";
  bool described = false;
  for (const auto& line : gesturing.describeStages()) described |= line.find("pose (an arm raised") != std::string::npos;
  EXPECT_TRUE(described);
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
