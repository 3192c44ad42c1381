// The shipped hand-landmark net (models/hand_landmarks.onnx, MediaPipe Hands' lite landmark model):
// its C++ decode against the package's own TF.js runtime on real crops, the turned crop's geometry,
// bad inputs, and the recognizer reading it on a near user's gesturing hand.
#include <cmath>
#include <filesystem>
#include <fstream>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>
#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>

#include "file_helpers.hpp"
#include "people_images.hpp"
#include "urgr/models/sha256.hpp"
#include "urgr/perception/hand_landmarks.hpp"
#include "urgr/perception/recognizer.hpp"

namespace {

namespace fs = std::filesystem;
using nlohmann::json;

const fs::path kModels = fs::path(URGR_SOURCE_DIR) / "models";
const fs::path kModel = kModels / "hand_landmarks.onnx";

urgr::HandLandmarker& shipped() {
  static urgr::HandLandmarker landmarker(kModel.string());
  return landmarker;
}

json fixture() {
  std::ifstream in(fs::path(URGR_SOURCE_DIR) / "test" / "fixtures" / "pose" / "handlandmark_lite_tfjs.json");
  EXPECT_TRUE(in.good());
  return json::parse(in);
}

// The fixture's upright crops around hand-marked wrists: the same net input (its sha256), and every
// landmark within 1e-3 px of the TF.js graph's on the 224-px input.
TEST(HandLandmarks, MatchTheTfjsGraphOnRealCrops) {
  const json doc = fixture();
  ASSERT_EQ(doc["onnx_sha256"], shipped().sidecar().onnx_sha256) << "the fixture belongs to another model file";
  const int size = doc["input_size"];
  double worst = 0;
  int crops = 0;
  for (const json& crop : doc["crops"]) {
    SCOPED_TRACE(crop["person"].get<std::string>() + ":" + crop["wrist"].get<std::string>());
    const json* person = urgr_test::peopleImages().person(crop["person"]);
    ASSERT_NE(person, nullptr);
    const cv::Mat& image = urgr_test::peopleImages().imageOf(*person);
    ASSERT_FALSE(image.empty());
    const cv::Point2f centre(crop["centre"][0].get<float>(), crop["centre"][1].get<float>());
    const float side = crop["side"].get<float>();
    const cv::Mat input = shipped().netInput(image, centre, side);
    ASSERT_EQ(input.size(), cv::Size(size, size));
    EXPECT_EQ(urgr::sha256Hex(input.data, input.total() * input.elemSize()), crop["input_sha256"].get<std::string>());
    const urgr::HandLandmarks hand = shipped().estimate(image, centre, side);
    ASSERT_EQ(hand.points.size(), 21u);
    EXPECT_NEAR(hand.presence, crop["hand_flag"].get<double>(), 1e-4);
    const double left = crop["crop"][0].get<double>(), top = crop["crop"][1].get<double>();
    for (std::size_t i = 0; i < 21; ++i) {
      // frame pixel-centre coordinates back to net-input pixels
      const double x = (hand.points[i].point.x + 0.5 - left) * size / side;
      const double y = (hand.points[i].point.y + 0.5 - top) * size / side;
      worst = std::max({worst, std::abs(x - crop["landmarks"][i][0].get<double>()),
                        std::abs(y - crop["landmarks"][i][1].get<double>())});
    }
    ++crops;
  }
  EXPECT_EQ(crops, 13);
  EXPECT_LE(worst, 1e-3) << "px on the " << size << "-px input";
  RecordProperty("worst_landmark_px", std::to_string(worst));
}

// A crop turned so that `up` is the net's up reads the same hand as the upright crop of the same
// pixels turned: a frame rotated by 90 degrees, read with up = the old up turned likewise, gives the
// same landmarks once rotated back.
TEST(HandLandmarks, ATurnedCropMapsBackToTheFrame) {
  const json* person = urgr_test::peopleImages().person("basketball2_left");
  ASSERT_NE(person, nullptr);
  const cv::Mat& image = urgr_test::peopleImages().imageOf(*person);
  ASSERT_FALSE(image.empty());
  const cv::Point2f centre((*person)["wrists"]["right_wrist"][0].get<float>(),
                           (*person)["wrists"]["right_wrist"][1].get<float>());
  const float side = 120;
  const urgr::HandLandmarks upright = shipped().estimate(image, centre, side);
  ASSERT_FALSE(upright.empty());
  cv::Mat turned;
  cv::rotate(image, turned, cv::ROTATE_90_CLOCKWISE);  // (x, y) -> (rows - 1 - y, x)
  const float rows = static_cast<float>(image.rows);
  // The crop's corner is round(centre - side / 2): with a whole-pixel centre and an even side the
  // turned square holds exactly the turned pixels of the upright one when its centre is (rows - y, x).
  const cv::Point2f turned_centre(rows - centre.y, centre.x);
  const urgr::HandLandmarks read = shipped().estimate(turned, turned_centre, side, {1, 0});
  ASSERT_EQ(read.points.size(), 21u);
  double worst = 0;
  for (std::size_t i = 0; i < 21; ++i) {
    const cv::Point2f back(read.points[i].point.y, rows - 1 - read.points[i].point.x);
    worst = std::max(worst, static_cast<double>(cv::norm(back - upright.points[i].point)));
  }
  // The two crops sample the same points of the same pixels; warpAffine (the turned crop) rounds its
  // sampling positions to 1/32 px where resize (the upright one) does not, which moves landmarks by
  // up to ~1 px (measured 0.998).
  EXPECT_LT(worst, 1.5) << "px in a " << side << "-px crop";
  EXPECT_NEAR(read.presence, upright.presence, 0.02);
  // And a turn the wrong way round reads something else.
  const urgr::HandLandmarks wrong = shipped().estimate(turned, turned_centre, side, {-1, 0});
  double moved = 0;
  for (std::size_t i = 0; i < 21; ++i) {
    const cv::Point2f back(wrong.points[i].point.y, rows - 1 - wrong.points[i].point.x);
    moved = std::max(moved, static_cast<double>(cv::norm(back - upright.points[i].point)));
  }
  EXPECT_GT(moved, 5.0);
}

TEST(HandLandmarks, BadInputsAreAnEmptyReadingOrANamedError) {
  const cv::Mat frame(120, 160, CV_8UC3, cv::Scalar(90, 120, 150));
  const float nan = std::numeric_limits<float>::quiet_NaN();
  EXPECT_TRUE(shipped().estimate(frame, {nan, 10}, 40).empty());
  EXPECT_TRUE(shipped().estimate(frame, {50, 50}, 1.5f).empty());
  EXPECT_TRUE(shipped().estimate(frame, {50, 50}, nan).empty());
  EXPECT_TRUE(shipped().estimate(frame, {50, 50}, 40, {0, 0}).empty());
  EXPECT_TRUE(shipped().estimate(frame, {-500, -500}, 40).empty()) << "a square that misses the frame";
  EXPECT_FALSE(shipped().estimate(frame, {-10, -10}, 40).empty()) << "one that reaches it reads black past its edge";
  EXPECT_TRUE(shipped().estimate(frame, {-7e28f, 10}, 40).empty()) << "a centre no integer corner can hold";
  EXPECT_TRUE(shipped().estimate(frame, {50, 50}, 1e30f).empty()) << "a square of many frames";
  EXPECT_TRUE(shipped().estimate(frame, {50, 50}, 641).empty());
  EXPECT_FALSE(shipped().estimate(frame, {50, 50}, 640).empty());
  EXPECT_THROW(shipped().estimate(cv::Mat(), {50, 50}, 40), urgr::Error);
  EXPECT_THROW(shipped().estimate(cv::Mat(10, 10, CV_8UC1), {5, 5}, 8), urgr::Error);

  urgr_test::TempDir dir;
  fs::copy_file(kModel, dir.path / "hand_landmarks.onnx");
  json sidecar = json::parse(urgr_test::readBytes(kModels / "hand_landmarks.json"));
  sidecar["output"]["kind"] = "movenet_singlepose";
  urgr_test::writeBytes(dir.path / "hand_landmarks.json", sidecar.dump());
  const std::string error = urgr_test::errorOf([&] { urgr::HandLandmarker((dir.path / "hand_landmarks.onnx").string()); });
  EXPECT_NE(error.find("hand_landmarks_21"), std::string::npos) << error;
  sidecar["output"]["kind"] = "hand_landmarks_21";
  sidecar["landmarks"].erase(sidecar["landmarks"].begin());
  urgr_test::writeBytes(dir.path / "hand_landmarks.json", sidecar.dump());
  EXPECT_NE(urgr_test::errorOf([&] { urgr::HandLandmarker((dir.path / "hand_landmarks.onnx").string()); }).find("21"),
            std::string::npos);
}

// The recognizer on a rendered demo frame of a user 4 m away holding his right hand up (a stop): the
// pose's forearm is long enough, the landmarks lie on that hand; with a higher threshold they are not read.
TEST(HandLandmarks, TheRecognizerReadsTheNearUsersGesturingHand) {
  urgr::RecognizerConfig config;
  config.detector_model = (kModels / "person_detector.onnx").string();
  config.pose_model = (kModels / "pose_estimator.onnx").string();
  config.hand_landmarks_model = kModel.string();
  config.finder.tiles_per_frame = 9;
  config.hand_landmarks_min_forearm_px = 10;
  const cv::Mat bgr = cv::imread(
      (fs::path(URGR_SOURCE_DIR) / "test" / "fixtures" / "demo" / "frames" / "frame_00030.jpg").string(),
      cv::IMREAD_COLOR);
  ASSERT_FALSE(bgr.empty());
  urgr::Recognizer recognizer(config);
  const urgr::Recognition r = recognizer.recognize(bgr);
  ASSERT_EQ(r.arm, "right");
  ASSERT_EQ(r.hand_landmarks.points.size(), 21u);
  EXPECT_GT(r.ms.hand_landmarks, 0);
  const urgr::Keypoint* pose_wrist = r.pose.find("right_wrist");
  const urgr::Keypoint* pose_elbow = r.pose.find("right_elbow");
  ASSERT_TRUE(pose_wrist && pose_elbow);
  const double forearm = cv::norm(pose_wrist->point - pose_elbow->point);
  // Every landmark inside the crop it read, around the pose's hand.
  for (const urgr::Keypoint& k : r.hand_landmarks.points) {
    EXPECT_LT(cv::norm(k.point - r.hand_landmarks.centre), r.hand_landmarks.side) << k.name;
  }
  EXPECT_NEAR(r.hand_landmarks.side, config.hand_landmarks_side_over_forearm * forearm, 1.0);
  bool described = false;
  for (const auto& line : recognizer.describeStages()) described |= line.find("hand landmarks") != std::string::npos;
  EXPECT_TRUE(described);

  config.hand_landmarks_min_forearm_px = 4000;
  urgr::Recognizer far(config);
  EXPECT_TRUE(far.recognize(bgr).hand_landmarks.empty()) << "a forearm under the threshold: not read";
  config.pose_model.clear();
  EXPECT_THROW(urgr::Recognizer{config}, urgr::Error) << "hand landmarks without a pose net";
}

}  // namespace
