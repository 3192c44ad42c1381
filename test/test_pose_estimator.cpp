// PoseEstimator on the shipped MoveNet Lightning model (models/pose_estimator.*): the C++ crop, net and
// decode against the package's own TF.js graph (keypoints recorded in test/fixtures/pose/
// movenet_lightning_tfjs.json by scripts/validate_tfjs.py), hand-marked wrists of real people
// (test/fixtures/pose/people.json; the photos are read where opencv-doc and python3-skimage install
// them), bad inputs and bad sidecars.
#include <algorithm>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <functional>
#include <limits>
#include <map>
#include <random>
#include <sstream>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/videoio.hpp>

#include "file_helpers.hpp"
#include "people_images.hpp"
#include "urgr/common/error.hpp"
#include "urgr/perception/pose_estimator.hpp"
#include "urgr/models/sha256.hpp"

namespace {

namespace fs = std::filesystem;
using nlohmann::json;

const fs::path kModel = fs::path(URGR_SOURCE_DIR) / "models" / "pose_estimator.onnx";
const fs::path kFixtures = fs::path(URGR_SOURCE_DIR) / "test" / "fixtures" / "pose";

json readJson(const fs::path& path) {
  std::ifstream in(path);
  EXPECT_TRUE(in.good()) << path;
  return json::parse(in);
}


using urgr_test::errorOf;
using urgr_test::TempDir;
using urgr_test::writeBytes;

urgr::PoseEstimator& shippedEstimator() {
  static urgr::PoseEstimator estimator(kModel.string());
  return estimator;
}

using urgr_test::PeopleImages;
using urgr_test::peopleImages;

cv::Rect2f boxOf(const json& person) {
  const auto b = person["box"].get<std::vector<float>>();
  return cv::Rect2f(b[0], b[1], b[2], b[3]);
}

// ------------------------------------------------------------------------------------------- the model
TEST(PoseEstimator, LoadsTheShippedModelWithItsSidecar) {
  urgr::PoseEstimator& estimator = shippedEstimator();
  const std::vector<std::string> coco = {"nose", "left_eye", "right_eye", "left_ear", "right_ear",
                                         "left_shoulder", "right_shoulder", "left_elbow", "right_elbow",
                                         "left_wrist", "right_wrist", "left_hip", "right_hip", "left_knee",
                                         "right_knee", "left_ankle", "right_ankle"};
  EXPECT_EQ(estimator.keypointNames(), coco);
  EXPECT_EQ(estimator.sidecar().model, "pose_estimator");
  EXPECT_EQ(estimator.sidecar().output_kind, "movenet_singlepose");
  EXPECT_EQ(estimator.sidecar().input.width, 192);
  EXPECT_EQ(estimator.sidecar().raw["crop"]["rule"], "square_box");
}

// The fixture was recorded from the package's TF.js graph, its own ArgMax/GatherNd decoder included,
// on the same crops. Tolerance: 1e-3 px on the 192-px net input, 1e-3 in score.
TEST(PoseEstimator, MatchesTheTfjsGraphOnRealCrops) {
  const json fixture = readJson(kFixtures / "movenet_lightning_tfjs.json");
  urgr::PoseEstimator& estimator = shippedEstimator();
  ASSERT_EQ(fixture["onnx_sha256"], estimator.sidecar().onnx_sha256)
      << "the fixture belongs to another pose_estimator.onnx: re-run scripts/validate_tfjs.py --model "
         "movenet_lightning --write-fixture";
  ASSERT_GE(fixture["crops"].size(), 10u);
  const int size = fixture["input_size"];
  double worst_px = 0, worst_score = 0;
  for (const json& record : fixture["crops"]) {
    const std::string id = record["person"];
    SCOPED_TRACE(id);
    const json* person = peopleImages().person(id);
    ASSERT_NE(person, nullptr) << id << " is not in people.json";
    const cv::Mat& image = peopleImages().imageOf(*person);
    if (image.empty()) continue;
    cv::Rect2f crop;
    const cv::Mat input = estimator.netInput(image, boxOf(*person), &crop);
    const auto expected_crop = record["crop"].get<std::vector<int>>();
    ASSERT_EQ(crop, cv::Rect2f(expected_crop[0], expected_crop[1], expected_crop[2], expected_crop[2]));
    ASSERT_TRUE(input.isContinuous());
    EXPECT_EQ(urgr::sha256Hex(std::string(input.ptr<char>(), input.total() * input.elemSize())),
              record["input_sha256"].get<std::string>())
        << "the net input differs from the one the TF.js values were recorded on (crop rule, resize or the "
           "image decoder changed)";
    const urgr::Pose pose = estimator.estimate(image, boxOf(*person));
    ASSERT_EQ(pose.keypoints.size(), 17u);
    EXPECT_EQ(pose.crop, crop);
    const double side = crop.width;
    for (std::size_t k = 0; k < 17; ++k) {
      const auto yxs = record["keypoints"][k].get<std::vector<double>>();
      const double x = crop.x + yxs[1] * side - 0.5, y = crop.y + yxs[0] * side - 0.5;
      // Image pixels back to net-input pixels: the tolerance is on the crop the net read.
      const double dx = std::abs(pose.keypoints[k].point.x - x) * size / side;
      const double dy = std::abs(pose.keypoints[k].point.y - y) * size / side;
      worst_px = std::max({worst_px, dx, dy});
      worst_score = std::max(worst_score, std::abs(pose.keypoints[k].score - yxs[2]));
      EXPECT_LE(std::max(dx, dy), 1e-3) << pose.keypoints[k].name;
      EXPECT_LE(std::abs(pose.keypoints[k].score - yxs[2]), 1e-3) << pose.keypoints[k].name;
    }
  }
  RecordProperty("worst_px_on_net_input", std::to_string(worst_px));
  RecordProperty("worst_score", std::to_string(worst_score));
  std::cout << "[ pose ] C++ against TF.js on " << fixture["crops"].size() << " real crops: worst " << worst_px
            << " px on the net input, score " << worst_score << "\n";
}

// Wrists marked by hand on zoomed views of real people (people.json). MoveNet Lightning at the
// shipped crop (the square of the box's longer side) puts 12 of the 13 marked wrists within 0.05 of the
// person height; the other, 0.065, is of a man half hidden by the woman behind him, whose box holds
// both. The test holds that: at least 12 within 0.05, none beyond 0.07.
TEST(PoseEstimator, FindsHandMarkedWristsOfRealPeople) {
  urgr::PoseEstimator& estimator = shippedEstimator();
  int marks = 0, within = 0;
  double worst = 0;
  std::ostringstream table;
  for (const json& person : peopleImages().people()) {
    if (person["wrists"].empty()) continue;
    const cv::Mat& image = peopleImages().imageOf(person);
    if (image.empty()) continue;
    const urgr::Pose pose = estimator.estimate(image, boxOf(person));
    ASSERT_FALSE(pose.empty()) << person["id"];
    const double height = person["height"];
    auto distances = [&](bool swap) {
      std::vector<std::pair<std::string, double>> out;
      for (const auto& [name, mark] : person["wrists"].items()) {
        const std::string other = name == "left_wrist" ? "right_wrist" : "left_wrist";
        const urgr::Keypoint* found = pose.find(swap ? other : name);
        EXPECT_NE(found, nullptr) << name;
        if (found == nullptr) continue;
        out.emplace_back(name, std::hypot(found->point.x - mark[0].get<double>(),
                                          found->point.y - mark[1].get<double>()) / height);
      }
      return out;
    };
    auto errors = distances(false);
    if (!person.value("sides_certain", true)) {
      // The side cannot be told from the picture: the assignment with the smaller worst distance.
      const auto swapped = distances(true);
      auto worst_of = [](const auto& list) {
        double w = 0;
        for (const auto& e : list) w = std::max(w, e.second);
        return w;
      };
      if (worst_of(swapped) < worst_of(errors)) errors = swapped;
    }
    for (const auto& [name, error] : errors) {
      ++marks;
      within += error <= 0.05;
      worst = std::max(worst, error);
      table << "  " << person["id"].get<std::string>() << " " << name << ": " << error << "\n";
      EXPECT_LE(error, 0.07) << person["id"] << " " << name;
    }
  }
  std::cout << "[ pose ] wrist distance from the hand marks, over person height:\n" << table.str();
  EXPECT_EQ(marks, 13);
  EXPECT_GE(within, 12) << "of " << marks << " marked wrists within 0.05 of the person height:\n" << table.str();
  RecordProperty("wrists_within_0_05", std::to_string(within) + " of " + std::to_string(marks));
  RecordProperty("worst_wrist_error", std::to_string(worst));
}

// -------------------------------------------------------------------------------------------- bad input
TEST(PoseEstimator, BadImagesAreErrorsBadBoxesGiveAnEmptyPose) {
  urgr::PoseEstimator& estimator = shippedEstimator();
  const cv::Rect2f box(10, 10, 40, 80);
  EXPECT_NE(errorOf([&] { estimator.estimate(cv::Mat(), box); }).find("8-bit 3-channel"), std::string::npos);
  EXPECT_NE(errorOf([&] { estimator.estimate(cv::Mat(100, 100, CV_8UC1, cv::Scalar(0)), box); }), "");
  EXPECT_NE(errorOf([&] { estimator.estimate(cv::Mat(100, 100, CV_32FC3, cv::Scalar::all(0)), box); }), "");
  EXPECT_NE(errorOf([&] { estimator.estimate(cv::Mat(100, 100, CV_8UC4, cv::Scalar::all(0)), box); }), "");
  EXPECT_NE(errorOf([&] { estimator.netInput(cv::Mat(), box); }), "");

  cv::Mat image(120, 160, CV_8UC3);
  cv::randu(image, 0, 255);
  const float nan = std::numeric_limits<float>::quiet_NaN();
  const float inf = std::numeric_limits<float>::infinity();
  const std::vector<std::pair<std::string, cv::Rect2f>> empty_cases = {
      {"empty", cv::Rect2f()},
      {"nan x", cv::Rect2f(nan, 10, 40, 80)},
      {"nan height", cv::Rect2f(10, 10, 40, nan)},
      {"inf width", cv::Rect2f(10, 10, inf, 80)},
      {"-inf y", cv::Rect2f(10, -inf, 40, 80)},
      {"negative size", cv::Rect2f(50, 50, -40, -80)},
      {"1.5 px wide", cv::Rect2f(10, 10, 1.5f, 80)},
      {"1 px tall", cv::Rect2f(10, 10, 40, 1)},
      {"left of the image", cv::Rect2f(-100, 10, 50, 80)},
      {"below the image", cv::Rect2f(10, 500, 40, 80)},
      {"touching the right edge only", cv::Rect2f(160, 10, 40, 80)},
      {"1 px inside the corner", cv::Rect2f(159, 119, 40, 80)},
  };
  for (const auto& [label, bad] : empty_cases) {
    cv::Rect2f crop(1, 2, 3, 4);
    urgr::Pose pose;
    EXPECT_NO_THROW(pose = estimator.estimate(image, bad)) << label;
    EXPECT_TRUE(pose.empty()) << label;
    EXPECT_EQ(pose.find("left_wrist"), nullptr) << label;
    EXPECT_TRUE(estimator.netInput(image, bad, &crop).empty()) << label;
    EXPECT_TRUE(crop.empty()) << label;
  }

  // Boxes that reach past the image are clipped to it: a pose, every keypoint finite.
  const std::vector<std::pair<std::string, cv::Rect2f>> clipped_cases = {
      {"half outside", cv::Rect2f(-20, 40, 60, 120)},
      {"huge", cv::Rect2f(-1e30f, -1e30f, 3e30f, 3e30f)},
      {"the whole image", cv::Rect2f(0, 0, 160, 120)},
      {"2 px", cv::Rect2f(80, 60, 2, 2)},
  };
  const double crop_scale = readJson(fs::path(kModel).replace_extension(".json"))["crop"]["scale"];
  for (const auto& [label, b] : clipped_cases) {
    const urgr::Pose pose = estimator.estimate(image, b);
    ASSERT_EQ(pose.keypoints.size(), 17u) << label;
    EXPECT_LE(pose.crop.width, crop_scale * 160 + 1) << label;
    for (const urgr::Keypoint& k : pose.keypoints) {
      EXPECT_TRUE(std::isfinite(k.point.x) && std::isfinite(k.point.y)) << label << " " << k.name;
      EXPECT_TRUE(k.score >= 0 && k.score <= 1) << label << " " << k.name;
    }
  }
  // A tiny image still works (the crop is upscaled from a few pixels).
  EXPECT_EQ(estimator.estimate(cv::Mat(3, 3, CV_8UC3, cv::Scalar::all(90)), cv::Rect2f(0, 0, 3, 3)).keypoints.size(), 17u);
  // The crop rule: a 40 x 80 box at (10, 10) -> a square of side 80 x crop.scale around (30, 50).
  const urgr::Pose pose = estimator.estimate(image, cv::Rect2f(10, 10, 40, 80));
  const float side = std::round(80 * crop_scale);
  EXPECT_EQ(pose.crop, cv::Rect2f(std::round(30 - side / 2), std::round(50 - side / 2), side, side));
  EXPECT_EQ(pose.keypoints[9].name, "left_wrist");
  EXPECT_EQ(pose.find("left_wrist"), &pose.keypoints[9]);
}

// ----------------------------------------------------------------------------------------- bad sidecars
class PoseSidecar : public ::testing::Test {
 protected:
  TempDir dir;
  json good = readJson(fs::path(URGR_SOURCE_DIR) / "models" / "pose_estimator.json");
  int count = 0;

  /// Writes `sidecar` beside a link to the shipped model and returns the error of loading it ("" if none).
  std::string load(const json& sidecar) {
    const std::string stem = "pose" + std::to_string(++count);
    const fs::path onnx = dir.path / (stem + ".onnx");
    std::error_code ec;
    fs::create_symlink(kModel, onnx, ec);
    if (ec) fs::copy_file(kModel, onnx);
    json copy = sidecar;
    copy["onnx"] = stem + ".onnx";
    writeBytes(dir.path / (stem + ".json"), copy.dump(2));
    last_sidecar = (dir.path / (stem + ".json")).string();
    return errorOf([&] { urgr::PoseEstimator estimator(onnx.string()); });
  }

  /// The error names the sidecar file and `needle` (a field, or what is wrong with it).
  void expectError(const json& sidecar, const std::string& needle) {
    const std::string error = load(sidecar);
    EXPECT_NE(error.find(last_sidecar), std::string::npos) << "names the file: " << error;
    EXPECT_NE(error.find(needle), std::string::npos) << "names " << needle << ": " << error;
  }

  std::string last_sidecar;
};

TEST_F(PoseSidecar, TheShippedSidecarLoadsFromACopy) { EXPECT_EQ(load(good), ""); }

TEST_F(PoseSidecar, WrongKeypointsAreNamed) {
  json s = good;
  s["keypoints"].erase(s["keypoints"].size() - 1);
  expectError(s, "\"keypoints\" names 16 keypoints");
  s = good;
  s.erase("keypoints");
  expectError(s, "missing \"keypoints\"");
  s = good;
  s["keypoints"][3] = s["keypoints"][4];
  expectError(s, "twice");
  s = good;
  s["keypoints"][0] = 7;
  expectError(s, "\"keypoints\" holds 7");
  // Both counts changed together: the graph's maps then do not have the declared 16 channels.
  s = good;
  s["keypoints"].erase(s["keypoints"].size() - 1);
  s["output"]["keypoint_count"] = 16;
  expectError(s, "\"output.shapes\"");
}

TEST_F(PoseSidecar, AnotherOutputKindOrModelIsRefused) {
  json s = good;
  s["output"]["kind"] = "blazepose";
  expectError(s, "\"output.kind\" must be \"movenet_singlepose\"");
  s = good;
  s["output"].erase("kind");
  expectError(s, "missing \"output.kind\"");
  s = good;
  s["model"] = "person_detector";
  expectError(s, "not \"pose_estimator\"");
  s = good;
  s.erase("output");
  expectError(s, "missing \"output\"");
}

TEST_F(PoseSidecar, MissingOrBadDecodeConstantsAreNamed) {
  for (const char* key : {"distance_offset", "coordinate_scale", "grid", "keypoint_count", "names", "shapes"}) {
    json s = good;
    s["output"].erase(key);
    expectError(s, std::string("missing \"output.") + key + "\"");
  }
  json s = good;
  s["output"]["distance_offset"] = 0;
  expectError(s, "\"output.distance_offset\" must be a finite positive number");
  s = good;
  s["output"]["distance_offset"] = "1.8";
  expectError(s, "\"output.distance_offset\"");
  s = good;
  s["output"]["coordinate_scale"] = {0.02};
  expectError(s, "\"output.coordinate_scale\" must be an array of 2");
  s = good;
  s["output"]["coordinate_scale"] = {0.02, -1};
  expectError(s, "\"output.coordinate_scale\" holds -1");
  s = good;
  s["output"]["grid"] = {48};
  expectError(s, "\"output.grid\"");
}

TEST_F(PoseSidecar, TheCropRuleIsChecked) {
  json s = good;
  s.erase("crop");
  expectError(s, "missing \"crop\"");
  s = good;
  s["crop"]["rule"] = "diag_over_a";
  expectError(s, "\"crop.rule\" must be \"square_box\"");
  s = good;
  s["crop"].erase("scale");
  expectError(s, "missing \"crop.scale\"");
  s = good;
  s["crop"]["scale"] = -1.25;
  expectError(s, "\"crop.scale\" must be a finite positive number");
  s = good;
  s["crop"]["scale"] = 40;
  expectError(s, "\"crop.scale\" must be at most 4");
}

TEST_F(PoseSidecar, OutputsThatDoNotMatchTheGraphAreRefusedAtLoad) {
  json s = good;
  s["output"]["names"][1] = "centre";
  s["output"]["shapes"]["centre"] = s["output"]["shapes"]["center"];
  EXPECT_NE(load(s).find("no output \"centre\""), std::string::npos) << load(s);
  // Declared on a 64 x 64 grid (Thunder's): the 48 x 48 maps of this graph are refused at start-up.
  s = good;
  s["output"]["grid"] = {64, 64};
  for (auto& [name, shape] : s["output"]["shapes"].items()) {
    shape[2] = 64;
    shape[3] = 64;
  }
  const std::string error = load(s);
  EXPECT_NE(error.find("has shape 1x17x48x48"), std::string::npos) << error;
  EXPECT_NE(error.find(last_sidecar), std::string::npos) << error;
}

TEST_F(PoseSidecar, AMissingOrAlteredModelFileIsNamed) {
  const std::string missing = (dir.path / "absent.onnx").string();
  EXPECT_NE(errorOf([&] { urgr::PoseEstimator e(missing); }).find((dir.path / "absent.json").string()), std::string::npos);
  writeBytes(dir.path / "absent.json", good.dump());
  EXPECT_NE(errorOf([&] { urgr::PoseEstimator e(missing); }).find(missing), std::string::npos);
  json s = good;
  s["onnx_sha256"] = std::string(64, '0');
  EXPECT_NE(load(s).find("does not match"), std::string::npos);
  writeBytes(dir.path / "broken.json", "{\"format\": ");
  EXPECT_NE(errorOf([&] { urgr::PoseEstimator e((dir.path / "broken.onnx").string()); }).find("not valid JSON"),
            std::string::npos);
}

}  // namespace
