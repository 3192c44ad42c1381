// The hand stage: the hand crop rule against the Python rule (hand_crop_cases.json, written
// by test/tools/make_test_models.py from training/urgr_train/crop.py), both nets against PyTorch, the
// start-up checks of the two sidecars, and the Recognizer (sequential and pipelined) running it.
#include <algorithm>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <functional>
#include <numeric>
#include <tuple>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>
#include <opencv2/imgcodecs.hpp>

#include "parity_helpers.hpp"
#include "urgr/perception/annotate.hpp"
#include "urgr/perception/crop.hpp"
#include "urgr/common/error.hpp"
#include "urgr/perception/gesture_classifier.hpp"
#include "urgr/perception/hand_stage.hpp"
#include "urgr/perception/model_manifest.hpp"
#include "urgr/perception/pipelined_recognizer.hpp"
#include "urgr/perception/recognizer.hpp"

namespace {

namespace fs = std::filesystem;
using urgr_test::maxAbsDiff;
using urgr_test::sha256Of;
using nlohmann::json;

const fs::path kTestModels(URGR_TEST_MODELS_DIR);
const fs::path kShippedModels = fs::path(URGR_SOURCE_DIR) / "models";
const fs::path kShippedFixtures = fs::path(URGR_SOURCE_DIR) / "test" / "fixtures" / "nets";
const std::string kLocator = (kTestModels / "hand_locator.onnx").string();
const std::string kClassifier = (kTestModels / "hand_classifier.onnx").string();

json readJson(const fs::path& path) {
  std::ifstream in(path);
  if (!in) throw std::runtime_error("cannot read " + path.string());
  return json::parse(in);
}

void writeJson(const fs::path& path, const json& doc) { std::ofstream(path) << doc.dump(2); }

std::string errorOf(const std::function<void()>& action) {
  try {
    action();
  } catch (const urgr::Error& e) {
    return e.what();
  }
  return "";
}

/// A copy of the test models' hand stage in a fresh folder, to break one file at a time.
fs::path copyOfTheHandModels(const std::string& name) {
  const fs::path dir = fs::path(::testing::TempDir()) / ("urgr_hand_" + name);
  fs::remove_all(dir);
  fs::create_directories(dir);
  for (const char* file : {"hand_locator.onnx", "hand_locator.json", "hand_classifier.onnx", "hand_classifier.json"}) {
    fs::copy_file(kTestModels / file, dir / file);
  }
  return dir;
}

cv::Mat noiseFrame(int width, int height, int seed) {
  cv::Mat image(height, width, CV_8UC3);
  cv::RNG(seed).fill(image, cv::RNG::UNIFORM, 0, 256);
  return image;
}

// ------------------------------------------------------------------------------------- crop rule

TEST(HandCropRule, MatchesThePythonRulePixelForPixel) {
  const json doc = readJson(kTestModels / "hand_crop_cases.json");
  const cv::Mat frame = cv::imread((kTestModels / doc["frame_png"].get<std::string>()).string(), cv::IMREAD_COLOR);
  ASSERT_EQ(frame.size(), cv::Size(doc["frame"][0].get<int>(), doc["frame"][1].get<int>()));
  ASSERT_GE(doc["cases"].size(), 12u);
  int past_the_frame = 0;
  for (const json& c : doc["cases"]) {
    SCOPED_TRACE(c.dump());
    const cv::Rect rect = urgr::handRegion({c["centre"][0].get<double>(), c["centre"][1].get<double>()},
                                           c["box_height"].get<double>(), c["side_over_box_height"].get<double>());
    const auto want = c["rect"].get<std::vector<int>>();
    ASSERT_EQ(rect, cv::Rect(want[0], want[1], want[2], want[3]));
    past_the_frame += (rect & cv::Rect(cv::Point(0, 0), frame.size())) != rect;
    const cv::Mat expected = cv::imread((kTestModels / c["crop_png"].get<std::string>()).string(), cv::IMREAD_COLOR);
    const cv::Mat got = urgr::cropHand(frame, rect, c["size"].get<int>());
    ASSERT_EQ(got.size(), expected.size());
    EXPECT_EQ(cv::norm(got, expected, cv::NORM_INF), 0);
    // The same from a part of the frame that holds the square's in-frame pixels (what Located keeps).
    const cv::Rect part = (rect & cv::Rect(cv::Point(0, 0), frame.size()));
    const cv::Mat from_part = urgr::cropHand(frame(part).clone(), rect, c["size"].get<int>(), part.tl(), frame.size());
    EXPECT_EQ(cv::norm(from_part, expected, cv::NORM_INF), 0);
  }
  EXPECT_GE(past_the_frame, 8) << "the cases must cover the edges and corners";
}

TEST(HandCropRule, RoundsHalvesUpAsFloorOfPlusHalf) {
  // side = floor(0.25 * 38 + 0.5) = 10 (9.5 up); x0 = floor(2.5 - 5 + 0.5) = -2 (std::round gives -3).
  EXPECT_EQ(urgr::handRegion({2.5, 20.0}, 38.0, 0.25), cv::Rect(-2, 15, 10, 10));
  EXPECT_EQ(urgr::handRegion({10, 10}, 1.0, 0.1).size(), cv::Size(1, 1)) << "at least one pixel";
}

TEST(HandCropRule, BadInputIsAnErrorNamingTheValue) {
  EXPECT_NE(errorOf([] { urgr::handRegion({NAN, 3}, 40, 0.28); }).find("centre"), std::string::npos);
  EXPECT_NE(errorOf([] { urgr::handRegion({3, 3}, 0, 0.28); }).find("box height 0"), std::string::npos);
  EXPECT_NE(errorOf([] { urgr::handRegion({3, 3}, 40, -1); }).find("side_over_box_height -1"), std::string::npos);
  EXPECT_THROW(urgr::handRegion({1e12, 3}, 40, 0.28), urgr::Error);
  const cv::Mat frame(48, 64, CV_8UC3, cv::Scalar::all(9));
  EXPECT_NE(errorOf([&] { urgr::cropHand(frame, {70, 10, 5, 5}, 16); }).find("outside the 64x48 frame"), std::string::npos);
  EXPECT_THROW(urgr::cropHand(frame, {10, 10, 5, 5}, 0), urgr::Error);
  EXPECT_THROW(urgr::cropHand(cv::Mat(), {10, 10, 5, 5}, 16), urgr::Error);
  // A part of the frame that lacks some in-frame pixels of the square.
  EXPECT_NE(errorOf([&] { urgr::cropHand(frame(cv::Rect(0, 0, 20, 20)), {15, 15, 10, 10}, 16, {0, 0}, frame.size()); })
                .find("leaves the 20x20 part"),
            std::string::npos);
}

// ------------------------------------------------------------------------------------- parity

struct ParityCase {
  fs::path model;
  fs::path fixture;
};

// The test models always; the shipped ones (models/ and the one-locator pair in models/single_locator/)
// when they are there (their fixture must then exist).
std::vector<ParityCase> parityCases(const std::string& name) {
  std::vector<ParityCase> cases{{kTestModels / (name + ".onnx"), kTestModels / (name + "_parity.json")}};
  for (const fs::path& sub : {fs::path(), fs::path("single_locator")}) {
    if (fs::exists(kShippedModels / sub / (name + ".onnx"))) {
      cases.push_back({kShippedModels / sub / (name + ".onnx"), kShippedFixtures / sub / (name + "_parity.json")});
    }
  }
  return cases;
}

TEST(HandNetParity, LocatorMatchesPyTorch) {
  for (const auto& c : parityCases("hand_locator")) {
    SCOPED_TRACE(c.model.string());
    ASSERT_TRUE(fs::exists(c.fixture)) << "no parity fixture for " << c.model;
    const json fixture = readJson(c.fixture);
    ASSERT_EQ(fixture["onnx_sha256"].get<std::string>(), sha256Of(c.model)) << "the fixture belongs to another export";
    const double tolerance = fixture["tolerance_max_abs"].get<double>();
    urgr::HandLocator locator(c.model.string());
    ASSERT_EQ(locator.grid(), fixture["grid"].get<int>());
    const cv::Mat crop = cv::imread((c.fixture.parent_path() / fixture["input_png"].get<std::string>()).string(), cv::IMREAD_COLOR);
    ASSERT_FALSE(crop.empty());
    const auto outputs = locator.forwardTensors(crop);
    ASSERT_EQ(outputs.size(), 3u);
    const json& want = fixture["output"];
    const double heatmap = maxAbsDiff(outputs[0], want["heatmap"].get<std::vector<float>>());
    const double logits = maxAbsDiff(outputs[1], want["logits"]["logits"].get<std::vector<float>>());
    const double features = maxAbsDiff(outputs[2], want["features"].get<std::vector<float>>());
    std::cout << "hand_locator parity " << c.model << ": max abs diff heatmap " << heatmap << ", logits " << logits
              << ", features " << features << "\n";
    EXPECT_LE(heatmap, tolerance);
    EXPECT_LE(logits, tolerance);
    EXPECT_LE(features, tolerance);
    const urgr::HandLocation location = locator.locate(crop, cv::Rect(0, 0, crop.cols, crop.rows));
    EXPECT_EQ(location.cell, want["peak_cell"].get<int>());
    EXPECT_NEAR(location.confidence, want["peak_probability"].get<double>(), 1e-5);
    EXPECT_EQ(location.features.size(), static_cast<std::size_t>(locator.featureSize()));
  }
}

TEST(HandNetParity, ClassifierMatchesPyTorch) {
  for (const auto& c : parityCases("hand_classifier")) {
    SCOPED_TRACE(c.model.string());
    ASSERT_TRUE(fs::exists(c.fixture)) << "no parity fixture for " << c.model;
    const json fixture = readJson(c.fixture);
    ASSERT_EQ(fixture["onnx_sha256"].get<std::string>(), sha256Of(c.model)) << "the fixture belongs to another export";
    urgr::HandClassifier classifier(c.model.string());
    const cv::Mat hand = cv::imread((c.fixture.parent_path() / fixture["input_png"].get<std::string>()).string(), cv::IMREAD_COLOR);
    ASSERT_FALSE(hand.empty());
    const auto features = fixture["person_features"].get<std::vector<float>>();
    const auto logits = classifier.rawScores(hand, features);
    const auto expected = fixture["output"]["logits"].get<std::vector<float>>();
    ASSERT_EQ(logits.size(), expected.size());
    double worst = 0;
    for (std::size_t i = 0; i < logits.size(); ++i) worst = std::max(worst, std::abs(double(logits[i]) - expected[i]));
    std::cout << "hand_classifier parity " << c.model << ": max abs diff " << worst << "\n";
    EXPECT_LE(worst, fixture["tolerance_max_abs"].get<double>());
    EXPECT_EQ(std::string(urgr::gestureName(classifier.classify(hand, features).gesture)),
              fixture["output"]["class"].get<std::string>());
    // The features matter: other features, other logits (a classifier ignoring its second input fails).
    std::vector<float> other(features.size(), 0.0f);
    const auto changed = classifier.rawScores(hand, other);
    EXPECT_GT(std::abs(changed[0] - logits[0]) + std::abs(changed[1] - logits[1]), 1e-4);
  }
}

TEST(HandLocator, CellCentresTileTheCropRegionRowMajor) {
  urgr::HandLocator locator(kLocator);
  const int g = locator.grid();
  const cv::Rect region(100, 50, 80, 160);
  const cv::Point2d first = locator.cellCentre(0, region);
  EXPECT_DOUBLE_EQ(first.x, 100 + 0.5 / g * 80);
  EXPECT_DOUBLE_EQ(first.y, 50 + 0.5 / g * 160);
  const cv::Point2d second_row = locator.cellCentre(g + 2, region);  // row 1, column 2
  EXPECT_DOUBLE_EQ(second_row.x, 100 + 2.5 / g * 80);
  EXPECT_DOUBLE_EQ(second_row.y, 50 + 1.5 / g * 160);
  const cv::Point2d last = locator.cellCentre(g * g - 1, region);
  EXPECT_DOUBLE_EQ(last.x, 180 - 0.5 / g * 80);
  EXPECT_DOUBLE_EQ(last.y, 210 - 0.5 / g * 160);
}

// A 5 x 5 heat map, all cells at -inf-like logits but those given; cell (row, col).
std::vector<float> heatOf(int grid, std::initializer_list<std::tuple<int, int, float>> cells) {
  std::vector<float> heat(static_cast<std::size_t>(grid * grid), -30.0f);
  for (const auto& [row, col, logit] : cells) heat[static_cast<std::size_t>(row * grid + col)] = logit;
  return heat;
}

TEST(HeatPeakPoint, RadiusZeroIsTheFirstArgMaxCellCentre) {
  urgr::HandLocator locator(kLocator);
  const int g = locator.grid();
  const cv::Rect region(100, 50, 80, 160);
  std::vector<float> heat(static_cast<std::size_t>(g * g), 0.0f);
  heat[static_cast<std::size_t>(g + 2)] = 3.0f;
  heat[static_cast<std::size_t>(2 * g + 1)] = 3.0f;  // an equal later maximum: the first one wins
  const cv::Point2d p = urgr::heatPeakPoint(heat, g, region, 0);
  EXPECT_EQ(p, locator.cellCentre(g + 2, region));
}

TEST(HeatPeakPoint, WindowMeanLiesBetweenTwoEqualCellsAndIgnoresCellsOutsideTheWindow) {
  const cv::Rect region(0, 0, 50, 100);  // 5 x 5 grid: cells 10 px wide, 20 px tall
  // Equal logits in (2, 1) and (2, 2): the mean is on their shared edge, x = 2 cells, y = 2.5 cells.
  // (0, 4) is strong but 3 columns away, outside a radius-1 window.
  const std::vector<float> heat = heatOf(5, {{2, 1, 4.0f}, {2, 2, 4.0f}, {0, 4, 3.9f}});
  const cv::Point2d p = urgr::heatPeakPoint(heat, 5, region, 1);
  EXPECT_NEAR(p.x, 20.0, 1e-9);
  EXPECT_NEAR(p.y, 50.0, 1e-9);
  // With radius 3 the far cell is in the window and pulls the mean up and to the right.
  const cv::Point2d wide = urgr::heatPeakPoint(heat, 5, region, 3);
  EXPECT_GT(wide.x, 20.5);
  EXPECT_LT(wide.y, 49.0);
}

TEST(HeatPeakPoint, WindowIsClippedAtTheGridEdge) {
  const cv::Rect region(10, 20, 50, 50);
  // Peak in the corner cell (0, 0) with weight e^0, its right neighbour e^-ln3 = 1/3: u = (0.5 + 1.5/3) / (4/3).
  const std::vector<float> heat = heatOf(5, {{0, 0, 0.0f}, {0, 1, -static_cast<float>(std::log(3.0))}});
  const cv::Point2d p = urgr::heatPeakPoint(heat, 5, region, 2);
  EXPECT_NEAR(p.x, 10 + (0.5 + 1.5 / 3.0) / (4.0 / 3.0) * 10, 1e-5);
  EXPECT_NEAR(p.y, 20 + 0.5 * 10, 1e-4);  // the -30 cells weigh ~e^-30
}

TEST(HeatPeakPoint, BadInputIsAnError) {
  const cv::Rect region(0, 0, 10, 10);
  EXPECT_NE(errorOf([&] { urgr::heatPeakPoint(std::vector<float>(24, 0.0f), 5, region, 1); }).find("24 values"),
            std::string::npos);
  EXPECT_NE(errorOf([&] { urgr::heatPeakPoint(std::vector<float>(25, 0.0f), 5, region, -1); }).find("radius"),
            std::string::npos);
  std::vector<float> heat(25, 0.0f);
  heat[7] = NAN;
  EXPECT_NE(errorOf([&] { urgr::heatPeakPoint(heat, 5, region, 1); }).find("non-finite"), std::string::npos);
}

// ------------------------------------------------------------------------------------- sidecars

TEST(HandStageSidecars, FeatureCountsThatDifferAreRefusedNamingBothFiles) {
  const std::string other = (kTestModels / "hand_classifier_other_features.onnx").string();
  const std::string error = errorOf([&] { urgr::HandStage(kLocator, other); });
  EXPECT_NE(error.find("hand_locator.json"), std::string::npos) << error;
  EXPECT_NE(error.find("hand_classifier_other_features.json"), std::string::npos) << error;
  EXPECT_NE(error.find("person_features"), std::string::npos) << error;
  EXPECT_NO_THROW(urgr::HandStage(kLocator, kClassifier));
}

TEST(HandStageSidecars, MissingOrWrongBlocksAreNamed) {
  struct Breakage {
    const char* file;
    std::function<void(json&)> edit;
    const char* expected;
  };
  const std::vector<Breakage> breakages = {
      {"hand_classifier.json", [](json& d) { d.erase("hand_crop"); }, "\"hand_crop\""},
      {"hand_classifier.json", [](json& d) { d["hand_crop"]["rule"] = "diag_over_a"; }, "hand_crop.rule"},
      {"hand_classifier.json", [](json& d) { d["hand_crop"]["side_over_box_height"] = 0; }, "hand_crop.side_over_box_height"},
      {"hand_classifier.json", [](json& d) { d["hand_crop"]["border"] = "constant"; }, "hand_crop.border"},
      {"hand_classifier.json", [](json& d) { d["hand_crop"]["centre"] = "soft_argmax"; }, "hand_crop.centre"},
      {"hand_classifier.json", [](json& d) { d["hand_crop"].erase("window_radius"); }, "hand_crop.window_radius"},
      {"hand_classifier.json", [](json& d) { d["hand_crop"]["window_radius"] = 0; }, "hand_crop.window_radius"},
      {"hand_classifier.json", [](json& d) { d["hand_crop"]["window_radius"] = 40; }, "grid"},
      {"hand_classifier.json", [](json& d) { d["hand_crop"]["locator_mirror_average"] = "yes"; },
       "hand_crop.locator_mirror_average"},
      {"hand_classifier.json", [](json& d) { d.erase("inputs"); }, "\"inputs\""},
      {"hand_classifier.json", [](json& d) { d["inputs"]["person_features"]["size"] = -3; }, "inputs.person_features.size"},
      {"hand_classifier.json", [](json& d) { d.erase("classes"); }, "classes"},
      {"hand_classifier.json", [](json& d) { d["model"] = "gvit"; }, "\"model\" must be \"hand_classifier\""},
      {"hand_classifier.json", [](json& d) { d["inputs"]["person_features"]["locator_probe"]["pattern"] = "noise"; },
       "locator_probe.pattern"},
      {"hand_classifier.json", [](json& d) { d["inputs"]["person_features"]["locator_probe"]["tolerance"] = 0; },
       "locator_probe.tolerance"},
      {"hand_classifier.json", [](json& d) { d["inputs"]["person_features"]["locator_probe"]["features"].erase(0); },
       "locator_probe.features"},
      {"hand_classifier.json", [](json& d) { d["inputs"]["person_features"]["locator_probe"]["features"][0] = "x"; },
       "locator_probe.features"},
      {"hand_classifier.json", [](json& d) { d["inputs"]["person_features"]["locator_probe"] = 3; }, "locator_probe"},
      {"hand_locator.json", [](json& d) { d["output"].erase("grid"); }, "output.grid"},
      {"hand_locator.json", [](json& d) { d["output"]["grid"] = d["output"]["grid"].get<int>() + 1; }, "heatmap"},
      {"hand_locator.json", [](json& d) { d["output"]["features"] = 7; }, "features"},
      {"hand_locator.json", [](json& d) { d["output"]["kind"] = "class_logits"; }, "output.kind"},
      {"hand_locator.json", [](json& d) { d["output"]["names"] = {"heatmap", "logits"}; }, "\"features\" is missing"},
      {"hand_locator.json", [](json& d) { d.erase("classes"); }, "classes"},
      {"hand_locator.json", [](json& d) { d["training"]["sr_front"] = {{"model", 3}}; }, "training.sr_front.model"},
      {"hand_locator.json", [](json& d) { d["training"]["sr_front"] = "hqnet"; }, "training.sr_front.model"},
      {"hand_locator.json", [](json& d) { d["training"]["sr_front"] = {{"model", "esrgan"}}; }, "\"esrgan\""},
      {"hand_locator.json", [](json& d) { d["training"]["sr_front"] = {{"model", "bicubic"}}; }, "bicubic resize"},
  };
  for (const Breakage& b : breakages) {
    const fs::path dir = copyOfTheHandModels("blocks");
    json doc = readJson(dir / b.file);
    b.edit(doc);
    writeJson(dir / b.file, doc);
    const std::string error =
        errorOf([&] { urgr::HandStage((dir / "hand_locator.onnx").string(), (dir / "hand_classifier.onnx").string()); });
    SCOPED_TRACE(std::string(b.file) + ": " + error);
    EXPECT_NE(error.find((dir / b.file).string()), std::string::npos) << "names the file";
    EXPECT_NE(error.find(b.expected), std::string::npos) << "names the field";
  }
}

TEST(HandStagePairing, TheProbeImageIsThePatternTheTrainingCodeDraws) {
  const cv::Mat probe = urgr::locatorProbeImage(cv::Size(96, 90));
  ASSERT_EQ(probe.size(), cv::Size(96, 90));
  ASSERT_EQ(probe.type(), CV_8UC3);
  EXPECT_EQ(probe.at<cv::Vec3b>(0, 0), cv::Vec3b(0, 80, 160));
  EXPECT_EQ(probe.at<cv::Vec3b>(3, 2), cv::Vec3b(21, 101, 181));     // row y = 3, column x = 2
  EXPECT_EQ(probe.at<cv::Vec3b>(10, 90), cv::Vec3b(64, 144, 224));   // 320 + 80c, mod 256
}

TEST(HandStagePairing, TheClassifierRunsOnlyWithTheLocatorItWasFusedFor) {
  // The test models: a classifier sidecar whose probe is the test locator's (make_test_models.py,
  // computed in PyTorch; the check runs the exported locator in OpenCV).
  urgr::HandStage paired(kLocator, kClassifier);
  EXPECT_TRUE(paired.pairChecked());
  EXPECT_NE(paired.describe().find("probe checked"), std::string::npos) << paired.describe();
  // Another locator with the same feature count: its features on the probe differ, and it is refused
  // naming both files, where it would otherwise have run and classified garbage.
  const fs::path dir = copyOfTheHandModels("pairing");
  json doc = readJson(dir / "hand_classifier.json");
  auto& features = doc["inputs"]["person_features"]["locator_probe"]["features"];
  const double tolerance = doc["inputs"]["person_features"]["locator_probe"]["tolerance"].get<double>();
  double largest = 1.0;
  for (const auto& v : features) largest = std::max(largest, std::abs(v.get<double>()));
  const fs::path classifier = dir / "hand_classifier.onnx";
  features[0] = features[0].get<double>() + 0.5 * tolerance * largest;  // within the tolerance: the same locator
  writeJson(dir / "hand_classifier.json", doc);
  EXPECT_TRUE(urgr::HandStage(kLocator, classifier.string()).pairChecked());
  features[0] = features[0].get<double>() + 2 * tolerance * largest;  // past it: another locator
  writeJson(dir / "hand_classifier.json", doc);
  const std::string error = errorOf([&] { urgr::HandStage(kLocator, classifier.string()); });
  EXPECT_NE(error.find("fused for another hand locator"), std::string::npos) << error;
  EXPECT_NE(error.find((dir / "hand_classifier.json").string()), std::string::npos) << error;
  EXPECT_NE(error.find("hand_locator.onnx"), std::string::npos) << error;
  // A sidecar from before the probe: the pair runs, unchecked, and the start-up line says so.
  doc["inputs"]["person_features"].erase("locator_probe");
  writeJson(dir / "hand_classifier.json", doc);
  urgr::HandStage unchecked(kLocator, classifier.string());
  EXPECT_FALSE(unchecked.pairChecked());
  EXPECT_NE(unchecked.describe().find("NOT checked"), std::string::npos) << unchecked.describe();
}

TEST(HandStagePairing, TheShippedClassifierRecordsTheShippedLocator) {
  if (!fs::exists(kShippedModels / "hand_classifier.onnx")) GTEST_SKIP() << "no shipped hand stage";
  urgr::HandStage shipped((kShippedModels / "hand_locator.onnx").string(), (kShippedModels / "hand_classifier.onnx").string());
  EXPECT_TRUE(shipped.pairChecked());
}

// The one-locator pair kept beside the ensemble pair (models/single_locator/, for 2 cores at 30 Hz with
// the mirror read): each pair runs as shipped, and neither classifier runs behind the other's locator.
TEST(HandStagePairing, TheShippedPairsRunOnlyAsPairs) {
  const fs::path single = kShippedModels / "single_locator";
  if (!fs::exists(single / "hand_classifier.onnx") || !fs::exists(kShippedModels / "hand_classifier.onnx")) {
    GTEST_SKIP() << "no shipped hand stages";
  }
  urgr::HandStage one((single / "hand_locator.onnx").string(), (single / "hand_classifier.onnx").string());
  EXPECT_TRUE(one.pairChecked());
  const std::string crossed =
      errorOf([&] { urgr::HandStage((kShippedModels / "hand_locator.onnx").string(), (single / "hand_classifier.onnx").string()); });
  EXPECT_NE(crossed.find("features"), std::string::npos) << crossed;
  const std::string crossed_back =
      errorOf([&] { urgr::HandStage((single / "hand_locator.onnx").string(), (kShippedModels / "hand_classifier.onnx").string()); });
  EXPECT_NE(crossed_back.find("features"), std::string::npos) << crossed_back;
}

TEST(HandStageSidecars, LocatorOutputsAreReadByNameInAnyListedOrder) {
  const fs::path dir = copyOfTheHandModels("order");
  json doc = readJson(dir / "hand_locator.json");
  doc["output"]["names"] = {"features", "heatmap", "logits"};
  writeJson(dir / "hand_locator.json", doc);
  urgr::HandLocator reordered((dir / "hand_locator.onnx").string());
  urgr::HandLocator original(kLocator);
  const cv::Mat crop = noiseFrame(40, 40, 5);
  const auto a = reordered.forwardTensors(crop);
  const auto b = original.forwardTensors(crop);
  ASSERT_EQ(a.size(), 3u);
  for (std::size_t i = 0; i < 3; ++i) EXPECT_EQ(cv::norm(a[i], b[i], cv::NORM_INF), 0) << i;
}

// ------------------------------------------------------------------------------------- mirror read

std::vector<float> valuesOf(const cv::Mat& tensor) {
  return std::vector<float>(tensor.ptr<float>(), tensor.ptr<float>() + tensor.total());
}

// The CNN locator reads the pair as a batch of two; the GViT locator (sidecar input.max_batch 1: OpenCV
// 4.6 cannot batch its transformer) as two passes. Either way the read is the mean of the two.
class HandLocatorMirrorRead : public ::testing::TestWithParam<std::string> {};

INSTANTIATE_TEST_SUITE_P(BothBatchModes, HandLocatorMirrorRead,
                         ::testing::Values(kLocator, (kTestModels / "hand_locator_gvit.onnx").string()));

TEST_P(HandLocatorMirrorRead, TheMirrorReadIsTheMeanOfTheCropAndItsMirrorImage) {
  urgr::HandLocator locator(GetParam());
  EXPECT_EQ(locator.sidecar().input.max_batch, GetParam() == kLocator ? 0 : 1);
  const int g = locator.grid();
  // At the input size, so that mirroring the crop is mirroring the blob (no resize in between).
  const cv::Mat crop = noiseFrame(locator.inputSize().width, locator.inputSize().height, 21);
  cv::Mat mirror;
  cv::flip(crop, mirror, 1);
  const auto a = locator.forwardTensors(crop);
  const auto b = locator.forwardTensors(mirror);
  std::vector<float> heat(static_cast<std::size_t>(g * g));
  for (int row = 0; row < g; ++row) {
    for (int col = 0; col < g; ++col) {
      heat[static_cast<std::size_t>(row * g + col)] =
          0.5f * (a[0].ptr<float>()[row * g + col] + b[0].ptr<float>()[row * g + (g - 1 - col)]);
    }
  }
  const cv::Rect region(10, 20, 64, 80);
  const urgr::HandLocation read = locator.locate(crop, region, 1, true);
  const auto mean = [](const cv::Mat& x, const cv::Mat& y) {
    std::vector<float> m = valuesOf(x);
    for (std::size_t i = 0; i < m.size(); ++i) m[i] = 0.5f * (m[i] + y.ptr<float>()[i]);
    return m;
  };
  EXPECT_LE(maxAbsDiff(cv::Mat(read.features, true), mean(a[2], b[2])), 1e-6);
  EXPECT_LE(maxAbsDiff(cv::Mat(read.person_logits, true), mean(a[1], b[1])), 1e-6);
  const cv::Point2d want = urgr::heatPeakPoint(heat, g, region, 1);
  EXPECT_NEAR(read.centre.x, want.x, 1e-6);
  EXPECT_NEAR(read.centre.y, want.y, 1e-6);
  // Not a no-op: the plain read of a random crop differs from the mean.
  const urgr::HandLocation plain = locator.locate(crop, region, 1, false);
  EXPECT_GT(maxAbsDiff(cv::Mat(plain.features, true), read.features), 1e-4);
}

TEST(HandLocatorMirror, AMirrorSymmetricCropReadsTheSameEitherWay) {
  // A symmetric crop is its own mirror image, so the mean of the two reads is the crop's own read
  // (features and guess; not the heat map, which is averaged with its mirror): true of a left-right
  // mirror only, so a flip along the wrong axis fails here. The heat map's way back is checked above.
  urgr::HandLocator locator(kLocator);
  const int width = locator.inputSize().width;
  cv::Mat crop = noiseFrame(width, locator.inputSize().height, 8);
  cv::Mat left = crop(cv::Rect(0, 0, width / 2, crop.rows)), right;
  cv::flip(left, right, 1);
  right.copyTo(crop(cv::Rect(width - width / 2, 0, width / 2, crop.rows)));
  const cv::Rect region(0, 0, 96, 96);
  const urgr::HandLocation plain = locator.locate(crop, region, 0, false);
  const urgr::HandLocation read = locator.locate(crop, region, 0, true);
  // The same blob twice: equal to float rounding of the mean.
  EXPECT_LE(maxAbsDiff(cv::Mat(plain.features, true), read.features), 1e-7);
  EXPECT_LE(maxAbsDiff(cv::Mat(plain.person_logits, true), read.person_logits), 1e-7);
  cv::Mat upside_down;
  cv::flip(crop, upside_down, 0);  // the check can fail: the crop is not symmetric top to bottom
  EXPECT_GT(maxAbsDiff(cv::Mat(locator.locate(upside_down, region, 0, false).features, true), plain.features), 1e-5);
}

TEST(HandLocatorMirror, TheHandStageReadsTheLocatorAsTheClassifierSidecarSays) {
  urgr::HandStage plain(kLocator, kClassifier);
  EXPECT_FALSE(plain.classifier().locatorMirrorAverage()) << "the test models are exported without it";
  const fs::path dir = copyOfTheHandModels("mirror");
  json doc = readJson(dir / "hand_classifier.json");
  doc["hand_crop"]["locator_mirror_average"] = true;
  writeJson(dir / "hand_classifier.json", doc);
  urgr::HandStage mirrored((dir / "hand_locator.onnx").string(), (dir / "hand_classifier.onnx").string());
  EXPECT_TRUE(mirrored.classifier().locatorMirrorAverage());
  EXPECT_NE(mirrored.describe().find("mirror"), std::string::npos) << mirrored.describe();
  EXPECT_EQ(plain.describe().find("mirror"), std::string::npos) << plain.describe();

  const cv::Mat frame = noiseFrame(160, 120, 4);
  const cv::Rect region(40, 10, 60, 100);
  const cv::Mat crop = urgr::cropUser(frame, cv::Rect2f(50, 20, 40, 80), plain.locator().inputSize(), 6.5);
  const urgr::FramePart part = mirrored.keepFramePart(frame, region, 80);
  const urgr::LocatedHand hand = mirrored.locateHand(crop, region, 80, part);
  const urgr::HandLocation want =
      plain.locator().locate(crop, region, plain.classifier().centreWindowRadius(), true);
  EXPECT_LE(maxAbsDiff(cv::Mat(hand.location.features, true), want.features), 1e-6);
  EXPECT_EQ(hand.location.cell, want.cell);

  doc["hand_crop"].erase("locator_mirror_average");  // sidecars that predate the key: the plain read
  writeJson(dir / "hand_classifier.json", doc);
  EXPECT_FALSE(urgr::HandClassifier((dir / "hand_classifier.onnx").string()).locatorMirrorAverage());
}

// A person-crop classifier whose sidecar asks for the mirror read (output.mirror_average): the same
// mirror image as the locator's (urgr::mirrorImage), the two passes' logits averaged.
fs::path copyOfTheMirrorClassifier(const std::string& name) {
  const fs::path dir = fs::path(::testing::TempDir()) / ("urgr_cnn_" + name);
  fs::remove_all(dir);
  fs::create_directories(dir);
  for (const char* file : {"cnn_mirror.onnx", "cnn_mirror.json"}) fs::copy_file(kTestModels / file, dir / file);
  return dir;
}

TEST(ClassifierMirror, TheMirrorReadIsTheMeanOfTheLogitsOfTheCropAndItsMirrorImage) {
  urgr::GestureClassifier mirrored((kTestModels / "cnn_mirror.onnx").string());
  ASSERT_TRUE(mirrored.mirrorRead()) << "make_test_models.py exports it with output.mirror_average";
  const fs::path dir = copyOfTheMirrorClassifier("plain");
  json doc = readJson(dir / "cnn_mirror.json");
  doc["output"]["mirror_average"] = false;
  writeJson(dir / "cnn_mirror.json", doc);
  urgr::GestureClassifier plain((dir / "cnn_mirror.onnx").string());
  EXPECT_FALSE(plain.mirrorRead());

  // At the input size, so that mirroring the crop is mirroring the blob (no resize in between).
  const cv::Mat crop = noiseFrame(plain.inputSize().width, plain.inputSize().height, 31);
  cv::Mat mirror, upside_down;
  cv::flip(crop, mirror, 1);
  cv::flip(crop, upside_down, 0);
  const std::vector<float> a = plain.rawScores(crop);
  const std::vector<float> b = plain.rawScores(mirror);
  std::vector<float> mean(a.size());
  for (std::size_t i = 0; i < a.size(); ++i) mean[i] = 0.5f * (a[i] + b[i]);
  const std::vector<float> read = mirrored.rawScores(crop);
  // The random test net's logits move by ~1e-4 between the two reads; float rounding is ~1e-8.
  EXPECT_LE(maxAbsDiff(cv::Mat(read, true), mean), 1e-6);
  // Not a no-op, and a left-right mirror, not an upside-down one.
  EXPECT_GT(maxAbsDiff(cv::Mat(read, true), a), 2e-5);
  std::vector<float> wrong_axis = plain.rawScores(upside_down);
  for (std::size_t i = 0; i < a.size(); ++i) wrong_axis[i] = 0.5f * (a[i] + wrong_axis[i]);
  EXPECT_GT(maxAbsDiff(cv::Mat(read, true), wrong_axis), 2e-5);
  // classify() is the softmax of the averaged logits.
  const urgr::GestureScores scores = mirrored.classify(crop);
  const urgr::GestureScores want = urgr::scoresFromOutput(mean, mirrored.sidecar().classes, true, "want");
  EXPECT_EQ(scores.gesture, want.gesture);
  EXPECT_NEAR(scores.confidence, want.confidence, 1e-5);

  // The start-up lines say which reading runs.
  const auto said = [](const std::string& model) {
    urgr::RecognizerConfig config;
    config.classifier_model = model;
    std::string classifier_line;
    for (const auto& line : urgr::Recognizer(config).describeStages()) {
      if (line.find("gesture classifier") == 0) classifier_line = line;
    }
    return classifier_line;
  };
  EXPECT_NE(said((kTestModels / "cnn_mirror.onnx").string()).find("mirror image"), std::string::npos);
  EXPECT_EQ(said((dir / "cnn_mirror.onnx").string()).find("mirror image"), std::string::npos);
}

TEST(ClassifierMirror, AnyClassifierGraphTakesItAndABadKeyIsRefused) {
  const fs::path dir = copyOfTheMirrorClassifier("bad");
  json doc = readJson(dir / "cnn_mirror.json");
  doc["output"]["mirror_average"] = "yes";
  writeJson(dir / "cnn_mirror.json", doc);
  const std::string error = errorOf([&] { urgr::GestureClassifier((dir / "cnn_mirror.onnx").string()); });
  EXPECT_NE(error.find((dir / "cnn_mirror.json").string()), std::string::npos) << error;
  EXPECT_NE(error.find("output.mirror_average"), std::string::npos) << error;

  // GViT's graph takes no batch (its class token is a batch-1 constant): two passes read it all the same.
  for (const char* file : {"gvit.onnx", "gvit.json"}) fs::copy_file(kTestModels / file, dir / file);
  urgr::GestureClassifier plain((dir / "gvit.onnx").string());
  EXPECT_FALSE(plain.mirrorRead()) << "sidecars written before the key, or without it: the plain read";
  doc = readJson(dir / "gvit.json");
  doc["output"]["mirror_average"] = true;
  writeJson(dir / "gvit.json", doc);
  urgr::GestureClassifier mirrored((dir / "gvit.onnx").string());
  const cv::Mat crop = noiseFrame(plain.inputSize().width, plain.inputSize().height, 5);
  cv::Mat mirror;
  cv::flip(crop, mirror, 1);
  const std::vector<float> a = plain.rawScores(crop);
  const std::vector<float> b = plain.rawScores(mirror);
  std::vector<float> mean(a.size());
  for (std::size_t i = 0; i < a.size(); ++i) mean[i] = 0.5f * (a[i] + b[i]);
  EXPECT_LE(maxAbsDiff(cv::Mat(mirrored.rawScores(crop), true), mean), 1e-6);
  EXPECT_GT(maxAbsDiff(cv::Mat(a, true), b), 2e-5) << "the two reads must differ for the check to mean anything";
}

TEST(HandLocatorMirror, HandMirrorReadOverridesTheSidecarAndSaysSo) {
  const fs::path dir = copyOfTheHandModels("mirror_override");
  json doc = readJson(dir / "hand_classifier.json");
  doc["hand_crop"]["locator_mirror_average"] = true;
  writeJson(dir / "hand_classifier.json", doc);
  const std::string locator = (dir / "hand_locator.onnx").string();
  const std::string classifier = (dir / "hand_classifier.onnx").string();
  EXPECT_TRUE(urgr::HandStage(locator, classifier, urgr::MirrorRead::kAsModel).mirrorRead());
  urgr::HandStage off(locator, classifier, urgr::MirrorRead::kOff);
  EXPECT_FALSE(off.mirrorRead());
  EXPECT_NE(off.describe().find("mirror read off by hand_mirror_read: the classifier was fused with it"), std::string::npos)
      << off.describe();
  urgr::HandStage on(kLocator, kClassifier, urgr::MirrorRead::kOn);
  EXPECT_TRUE(on.mirrorRead());
  EXPECT_NE(on.describe().find("mirror read on by hand_mirror_read: the classifier was fused without it"), std::string::npos)
      << on.describe();
  EXPECT_EQ(urgr::HandStage(kLocator, kClassifier).describe().find("hand_mirror_read"), std::string::npos);

  // What locateHand reads follows the override, not the sidecar.
  const cv::Mat frame = noiseFrame(160, 120, 6);
  const cv::Rect region(40, 10, 60, 100);
  const cv::Mat crop = urgr::cropUser(frame, cv::Rect2f(50, 20, 40, 80), off.locator().inputSize(), 6.5);
  const urgr::HandLocation plain = off.locator().locate(crop, region, off.classifier().centreWindowRadius(), false);
  const urgr::LocatedHand hand = off.locateHand(crop, region, 80, off.keepFramePart(frame, region, 80));
  EXPECT_LE(maxAbsDiff(cv::Mat(hand.location.features, true), plain.features), 1e-7);

  for (const char* name : {"model", "on", "off"}) EXPECT_EQ(urgr::mirrorReadName(urgr::mirrorReadFromName(name)), std::string(name));
  const std::string error = errorOf([] { urgr::mirrorReadFromName("sideways"); });
  EXPECT_NE(error.find("hand_mirror_read"), std::string::npos) << error;
  EXPECT_NE(error.find("sideways"), std::string::npos) << error;
}

TEST(HandStageSidecars, SwappedOrMissingFilesAreNamed) {
  EXPECT_NE(errorOf([] { urgr::HandStage(kClassifier, kLocator); }).find("\"model\" must be \"hand_locator\""),
            std::string::npos);
  EXPECT_NE(errorOf([] { urgr::HandStage("/nonexistent/hand_locator.onnx", kClassifier); }).find("/nonexistent/hand_locator"),
            std::string::npos);
  const fs::path dir = copyOfTheHandModels("corrupt");
  std::ofstream(dir / "hand_classifier.onnx") << "not an onnx graph";
  EXPECT_NE(errorOf([&] { urgr::HandStage(kLocator, (dir / "hand_classifier.onnx").string()); })
                .find((dir / "hand_classifier.onnx").string()),
            std::string::npos);
}

TEST(HandStageSidecars, RecognizerNeedsBothHandModelsAndOnlyOneClassifier) {
  urgr::RecognizerConfig config;
  config.hand_locator_model = kLocator;
  std::string error = errorOf([&] { urgr::Recognizer recognizer(config); });
  EXPECT_NE(error.find("hand_classifier_model"), std::string::npos) << error;
  config = {};
  config.hand_classifier_model = kClassifier;
  error = errorOf([&] { urgr::Recognizer recognizer(config); });
  EXPECT_NE(error.find("hand_locator_model"), std::string::npos) << error;
  config.hand_locator_model = kLocator;
  config.classifier_model = (kTestModels / "gvit.onnx").string();
  error = errorOf([&] { urgr::Recognizer recognizer(config); });
  EXPECT_NE(error.find("choose one classifier"), std::string::npos) << error;
}

// ------------------------------------------------------------------------------------- recognizer

urgr::RecognizerConfig handConfig() {
  urgr::RecognizerConfig config;
  config.hand_locator_model = kLocator;
  config.hand_classifier_model = kClassifier;
  return config;
}

/// The hand stage worked out by hand from the full frame, for the recognizer to match.
struct ExpectedHand {
  cv::Rect region;
  urgr::GestureScores scores;
};
ExpectedHand expectedHand(const cv::Mat& frame, const urgr::Recognition& r, double crop_ratio) {
  urgr::HandLocator locator(kLocator);
  urgr::HandClassifier classifier(kClassifier);
  const cv::Rect2f box = r.persons[static_cast<std::size_t>(r.user)].box;
  const cv::Mat crop = urgr::cropUser(frame, box, locator.inputSize(), crop_ratio);
  const urgr::HandLocation location =
      locator.locate(crop, urgr::cropRegion(box, frame.size(), crop_ratio), classifier.centreWindowRadius(),
                     classifier.locatorMirrorAverage());
  const cv::Rect region = urgr::handRegion(location.centre, box.height, classifier.sideOverBoxHeight());
  return {region, classifier.classify(urgr::cropHand(frame, region, classifier.inputSize()), location.features)};
}

void expectSameScores(const urgr::GestureScores& a, const urgr::GestureScores& b) {
  EXPECT_EQ(a.gesture, b.gesture);
  for (std::size_t k = 0; k < urgr::kGestureCount; ++k) EXPECT_NEAR(a.probabilities[k], b.probabilities[k], 1e-6) << k;
}

TEST(RecognizerHandStage, TheGestureComesFromTheHandClassifierOnTheLocatedHand) {
  urgr::Recognizer recognizer(handConfig());
  const cv::Mat frame = noiseFrame(120, 160, 3);
  const urgr::Recognition r = recognizer.recognize(frame);
  ASSERT_TRUE(r.classified);
  ASSERT_TRUE(r.hand_located);
  EXPECT_FALSE(r.enhanced);
  const cv::Point hand_centre(r.hand_region.x + r.hand_region.width / 2, r.hand_region.y + r.hand_region.height / 2);
  EXPECT_TRUE(r.crop_region.contains(hand_centre)) << r.hand_region << " in " << r.crop_region;
  EXPECT_EQ(r.hand_region.width, static_cast<int>(std::floor(0.28 * 160 + 0.5)));
  EXPECT_GT(r.hand_confidence, 0.0f);
  EXPECT_LE(r.hand_confidence, 1.0f);
  const float sum = std::accumulate(r.scores.probabilities.begin(), r.scores.probabilities.end(), 0.0f);
  EXPECT_NEAR(sum, 1.0f, 1e-4f);
  const ExpectedHand expected = expectedHand(frame, r, recognizer.cropRatio());
  EXPECT_EQ(r.hand_region, expected.region);
  expectSameScores(r.scores, expected.scores);
  EXPECT_GT(r.ms.locate_hand, 0);
  EXPECT_GT(r.ms.classify, 0);
  bool described = false;
  for (const auto& line : recognizer.describeStages()) described |= line.find("hand stage") != std::string::npos;
  EXPECT_TRUE(described);
}

// user_policy gesturing: among several people the user is the one whose locator guess (plain read of
// each person crop) gives NONE the least probability, if below 0.5, read over the gesture_candidates
// best-scored only; the test nets are random, so the expectation is worked out here with another
// HandLocator, over frames until one where that choice is not the highest score (a no-op would pass
// the others).
TEST(RecognizerHandStage, GesturingPolicyChoosesThePersonTheLocatorReadsAsGesturing) {
  const std::vector<urgr::PersonDetection> people = {
      {{20, 40, 50, 150}, 0.9f}, {{120, 30, 60, 170}, 0.8f}, {{230, 50, 40, 130}, 0.7f}, {{290, 60, 25, 90}, 0.6f}};
  urgr::RecognizerConfig config = handConfig();
  config.finder.policy = urgr::UserPolicy::Gesturing;
  config.finder.gesture_candidates = 3;
  config.finder.tiles_per_frame = 0;
  urgr::Recognizer recognizer(config, [&](const cv::Mat&, const cv::Rect& region, float) {
    std::vector<urgr::PersonDetection> inside;
    for (const auto& p : people) {
      if ((cv::Rect2f(region) & p.box).area() >= p.box.area() * 0.999f) inside.push_back(p);
    }
    return inside;
  });
  urgr::HandLocator guess(kLocator);
  const std::size_t none = static_cast<std::size_t>(urgr::gestureId(urgr::Gesture::None));
  int not_the_highest_score = 0;
  for (int seed = 1; seed <= 12; ++seed) {
    const cv::Mat frame = noiseFrame(320, 240, seed);
    int expected = 0;  // the highest score
    double best = 0.5;
    for (std::size_t i = 0; i < 3; ++i) {
      const cv::Mat crop = urgr::cropUser(frame, people[i].box, guess.inputSize(), recognizer.cropRatio());
      const auto location = guess.locate(crop, urgr::cropRegion(people[i].box, frame.size(), recognizer.cropRatio()));
      const auto scores = urgr::scoresFromOutput(location.person_logits, guess.sidecar().classes, true, kLocator);
      if (1.0 - scores.probabilities[none] > best) {
        best = 1.0 - scores.probabilities[none];
        expected = static_cast<int>(i);
      }
    }
    recognizer.reset();
    const urgr::Recognition r = recognizer.recognize(frame);
    ASSERT_GE(r.user, 0);
    EXPECT_EQ(r.persons[static_cast<std::size_t>(r.user)].box, people[static_cast<std::size_t>(expected)].box)
        << "seed " << seed;
    EXPECT_EQ(r.people_guessed, 3) << "the guess read gesture_candidates people on this frame's search";
    EXPECT_GT(r.ms.user_guess, 0);
    EXPECT_LE(r.ms.user_guess, r.ms.detect) << "the guess is part of the search";
    not_the_highest_score += expected != 0;
  }
  EXPECT_GT(not_the_highest_score, 0) << "no frame tested a choice other than the highest score";

  bool described = false;
  for (const auto& line : recognizer.describeStages()) described |= line.find("person-crop guess") != std::string::npos;
  EXPECT_TRUE(described);

  urgr::RecognizerConfig no_classifier;
  no_classifier.finder.policy = urgr::UserPolicy::Gesturing;
  const std::string error = errorOf([&] { urgr::Recognizer r(no_classifier); });
  EXPECT_NE(error.find("gesturing"), std::string::npos) << error;
  EXPECT_NE(error.find("needs a body-pose model (pose_model) or a gesture classifier"), std::string::npos) << error;
}

TEST(RecognizerHandStage, MatchesTheWholeStageInPyTorch) {
  // hand_stage_case.json: locator -> argmax cell -> hand_rect -> crop_hand -> classifier, all in Python.
  const json doc = readJson(kTestModels / "hand_stage_case.json");
  const cv::Mat frame = cv::imread((kTestModels / doc["frame_png"].get<std::string>()).string(), cv::IMREAD_COLOR);
  ASSERT_FALSE(frame.empty());
  urgr::Recognizer recognizer(handConfig());
  const urgr::Recognition r = recognizer.recognize(frame);
  ASSERT_TRUE(r.hand_located);
  EXPECT_EQ(r.persons[0].box, cv::Rect2f(0, 0, frame.cols, frame.rows)) << "the case assumes a whole-frame box";
  const auto rect = doc["hand_rect"].get<std::vector<int>>();
  EXPECT_EQ(r.hand_region, cv::Rect(rect[0], rect[1], rect[2], rect[3]));
  const auto probabilities = doc["probabilities"].get<std::vector<double>>();
  for (std::size_t i = 0; i < urgr::kGestureCount; ++i) {
    EXPECT_NEAR(r.scores.probabilities[i], probabilities[i], 1e-4) << urgr::gestureName(urgr::kAllGestures[i]);
  }
  const auto best = std::max_element(probabilities.begin(), probabilities.end()) - probabilities.begin();
  EXPECT_EQ(urgr::gestureId(r.scores.gesture), best);
}

TEST(RecognizerHandStage, MatchesTheWholeStageInPyTorchWithTheMirrorRead) {
  // hand_stage_case_mirror.json: the same stage with the locator read as the mean of the crop and its
  // mirror image (hand_stage.run_locator), as a classifier sidecar with locator_mirror_average asks.
  const json doc = readJson(kTestModels / "hand_stage_case_mirror.json");
  ASSERT_TRUE(doc["locator_mirror_average"].get<bool>());
  const cv::Mat frame = cv::imread((kTestModels / doc["frame_png"].get<std::string>()).string(), cv::IMREAD_COLOR);
  ASSERT_FALSE(frame.empty());
  const fs::path dir = copyOfTheHandModels("mirror_stage");
  json sidecar = readJson(dir / "hand_classifier.json");
  sidecar["hand_crop"]["locator_mirror_average"] = true;
  writeJson(dir / "hand_classifier.json", sidecar);
  urgr::RecognizerConfig config;
  config.hand_locator_model = (dir / "hand_locator.onnx").string();
  config.hand_classifier_model = (dir / "hand_classifier.onnx").string();
  urgr::Recognizer recognizer(config);
  const urgr::Recognition r = recognizer.recognize(frame);
  ASSERT_TRUE(r.hand_located);
  const auto rect = doc["hand_rect"].get<std::vector<int>>();
  EXPECT_EQ(r.hand_region, cv::Rect(rect[0], rect[1], rect[2], rect[3]));
  const auto probabilities = doc["probabilities"].get<std::vector<double>>();
  for (std::size_t i = 0; i < urgr::kGestureCount; ++i) {
    EXPECT_NEAR(r.scores.probabilities[i], probabilities[i], 1e-4) << urgr::gestureName(urgr::kAllGestures[i]);
  }
  // The case's frame was chosen so that the plain read puts the hand elsewhere: it tells the two apart.
  urgr::Recognizer plain(handConfig());
  EXPECT_NE(plain.recognize(frame).hand_region, r.hand_region);
}

// A real person in a demo frame: the crop region is a part of the frame, and hand squares near its
// edge read frame pixels beyond it.
cv::Mat demoFrame(int index) {
  char name[80];
  std::snprintf(name, sizeof name, "%s/test/fixtures/demo/frames/frame_%05d.jpg", URGR_SOURCE_DIR, index);
  cv::Mat frame = cv::imread(name, cv::IMREAD_COLOR);
  EXPECT_FALSE(frame.empty()) << name;
  return frame;
}

urgr::RecognizerConfig fullHandConfig() {
  urgr::RecognizerConfig config = handConfig();
  config.detector_model = (kShippedModels / "person_detector.onnx").string();
  config.hqnet_model = (kTestModels / "hqnet.onnx").string();
  return config;
}

TEST(RecognizerHandStage, LocateKeepsWhatTheHandCropNeedsWhenTheFrameBufferIsReused) {
  urgr::Recognizer recognizer(fullHandConfig());
  cv::Mat frame = demoFrame(44);
  const urgr::Recognition reference = recognizer.recognize(frame);
  ASSERT_TRUE(reference.hand_located) << "the detector must find the demo clip's user";
  const ExpectedHand expected = expectedHand(frame, reference, recognizer.cropRatio());
  // HQ-Net changes the person crop the locator sees, so the region is checked without it below.
  EXPECT_TRUE(reference.crop_region.contains((reference.hand_region.tl() + reference.hand_region.br()) / 2));

  recognizer.reset();
  urgr::Recognizer::Located located = recognizer.locate(frame);
  frame.setTo(cv::Scalar::all(0));  // the caller reuses its buffer before the nets run
  const urgr::Recognition late = recognizer.enhanceAndClassify(std::move(located));
  EXPECT_EQ(late.hand_region, reference.hand_region);
  expectSameScores(late.scores, reference.scores);
  if (!reference.enhanced) {
    EXPECT_EQ(reference.hand_region, expected.region);
    expectSameScores(reference.scores, expected.scores);
  }
}

TEST(RecognizerHandStage, AnHqNetOfAnotherInputSizeThanTheLocatorIsRefused) {
  urgr::RecognizerConfig config;
  config.hqnet_model = (kTestModels / "hqnet.onnx").string();  // 32 px
  config.hand_locator_model = (kShippedModels / "hand_locator.onnx").string();  // 96 px
  config.hand_classifier_model = (kShippedModels / "hand_classifier.onnx").string();
  try {
    urgr::Recognizer recognizer(config);
    FAIL() << "a 32-px HQ-Net in front of a 96-px locator was accepted";
  } catch (const urgr::Error& e) {
    const std::string what = e.what();
    EXPECT_NE(what.find("32x32"), std::string::npos) << what;
    EXPECT_NE(what.find("96x96"), std::string::npos) << what;
    EXPECT_NE(what.find("hand locator"), std::string::npos) << what;
  }
  config.hqnet_model.clear();
  EXPECT_NO_THROW(urgr::Recognizer{config});
}

TEST(RecognizerHandStage, ALocatorTrainedBehindHqNetIsRefusedWithoutOne) {
  const fs::path dir = copyOfTheHandModels("sr_front");
  json doc = readJson(dir / "hand_locator.json");
  doc["training"]["sr_front"] = {{"model", "hqnet"}, {"hqnet_checkpoint", "runs/hqnet/best.pt"}, {"max_diag", 230.0}};
  writeJson(dir / "hand_locator.json", doc);
  urgr::RecognizerConfig config;
  config.hand_locator_model = (dir / "hand_locator.onnx").string();
  config.hand_classifier_model = (dir / "hand_classifier.onnx").string();
  const std::string error = errorOf([&] { urgr::Recognizer recognizer(config); });
  EXPECT_NE(error.find(config.hand_locator_model), std::string::npos) << error;
  EXPECT_NE(error.find("hqnet_model"), std::string::npos) << error;
  config.hqnet_model = (kTestModels / "hqnet.onnx").string();
  const auto saysUntrainedPairing = [](const urgr::Recognizer& r) {
    for (const auto& line : r.describeStages()) {
      if (line.rfind("HQ-Net", 0) == 0) return line.find("trained on unrestored crops") != std::string::npos;
    }
    ADD_FAILURE() << "no HQ-Net line";
    return false;
  };
  urgr::Recognizer behind(config);
  EXPECT_FALSE(saysUntrainedPairing(behind));
  // The shipped kind of locator (no sr_front: trained on unrestored crops) runs behind HQ-Net, and
  // the start-up description says it was not trained that way.
  config.hand_locator_model = kLocator;
  config.hand_classifier_model = kClassifier;
  urgr::Recognizer plain(config);
  EXPECT_TRUE(saysUntrainedPairing(plain));
  config.hqnet_model.clear();
  EXPECT_NO_THROW(urgr::Recognizer{config});
}

TEST(RecognizerHandStage, WithoutHqNetMatchesTheRuleOnTheFullFrame) {
  urgr::RecognizerConfig config = fullHandConfig();
  config.hqnet_model.clear();
  urgr::Recognizer recognizer(config);
  for (int index : {10, 44, 120, 250}) {
    SCOPED_TRACE("frame " + std::to_string(index));
    const cv::Mat frame = demoFrame(index);
    recognizer.reset();
    const urgr::Recognition r = recognizer.recognize(frame);
    if (!r.user_found()) continue;
    ASSERT_TRUE(r.hand_located);
    const ExpectedHand expected = expectedHand(frame, r, recognizer.cropRatio());
    EXPECT_EQ(r.hand_region, expected.region);
    expectSameScores(r.scores, expected.scores);
  }
}

TEST(RecognizerHandStage, PipelinedGivesTheSequentialResults) {
  std::vector<cv::Mat> frames;
  for (int i = 40; i < 50; ++i) frames.push_back(demoFrame(i));
  const urgr::RecognizerConfig config = fullHandConfig();
  urgr::Recognizer sequential(config);
  std::vector<urgr::Recognition> expected;
  for (const auto& frame : frames) expected.push_back(sequential.recognize(frame));

  std::vector<urgr::PipelinedResult> delivered;
  {
    urgr::PipelinedRecognizer pipelined(config, [&](urgr::PipelinedResult&& r) { delivered.push_back(std::move(r)); });
    cv::Mat buffer;  // one buffer for every frame, as a camera driver reuses its own
    for (const auto& frame : frames) {
      frame.copyTo(buffer);
      pipelined.submit(buffer);
    }
    pipelined.flush();
  }
  ASSERT_EQ(delivered.size(), frames.size());
  int located = 0;
  for (std::size_t i = 0; i < frames.size(); ++i) {
    SCOPED_TRACE("frame " + std::to_string(i));
    const urgr::Recognition& got = delivered[i].get();
    EXPECT_EQ(got.crop_region, expected[i].crop_region);
    ASSERT_EQ(got.hand_located, expected[i].hand_located);
    located += got.hand_located;
    EXPECT_EQ(got.hand_region, expected[i].hand_region);
    EXPECT_NEAR(got.hand_confidence, expected[i].hand_confidence, 1e-6);
    expectSameScores(got.scores, expected[i].scores);
  }
  EXPECT_GE(located, 5);
}

TEST(RecognizerHandStage, TheOverlayDrawsTheHandSquare) {
  urgr::Recognizer recognizer(handConfig());
  const cv::Mat frame(160, 120, CV_8UC3, cv::Scalar::all(30));
  const urgr::Recognition r = recognizer.recognize(frame);
  ASSERT_TRUE(r.hand_located);
  cv::Mat overlay = frame.clone();
  urgr::drawRecognition(overlay, r, 0);
  cv::Mat hand_colour;
  cv::inRange(overlay, urgr::kHandBoxColor, urgr::kHandBoxColor, hand_colour);
  EXPECT_GT(cv::countNonZero(hand_colour), r.hand_region.width);
}

}  // namespace

// ------------------------------------------------------------------------------------- quick read

// The shipped recognizer with the manifest's quick read (the one-locator pair, no mirror read, ahead of
// the two-locator pair), against the same recognizer without it and against one that runs only the
// quick pair, frame by frame on the demo clip: where the quick read answered, its answer is the quick
// pair's alone and that pair was at least min_confidence sure; where it passed on, the answer is the
// full pair's and the quick pair was less sure. Both must happen on these frames, or the test would
// not tell a quick read that always (or never) answers from a right one.
TEST(HandQuickRead, TheQuickPairAnswersWhenSureAndPassesTheFrameOnOtherwise) {
  const urgr::ModelSelection shipped = urgr::selectModels(kShippedModels.string(), {});
  ASSERT_FALSE(shipped.hand_quick_locator_model.empty()) << "the shipped manifest has a quick read";
  urgr::RecognizerConfig with_quick;
  shipped.applyTo(with_quick);
  urgr::RecognizerConfig full = with_quick;
  full.hand_quick_locator_model = full.hand_quick_classifier_model = "";
  urgr::RecognizerConfig quick_alone = full;
  quick_alone.hand_locator_model = shipped.hand_quick_locator_model;
  quick_alone.hand_classifier_model = shipped.hand_quick_classifier_model;
  quick_alone.hand_mirror_read = urgr::MirrorRead::kOff;
  urgr::Recognizer a(with_quick), b(full), c(quick_alone);
  int answered = 0, passed_on = 0;
  for (int n = 0; n < 288; n += 12) {
    char name[64];
    std::snprintf(name, sizeof name, "frame_%05d.jpg", n);
    const cv::Mat frame = cv::imread((kShippedFixtures.parent_path() / "demo" / "frames" / name).string());
    ASSERT_FALSE(frame.empty()) << name;
    const urgr::Recognition ra = a.recognize(frame), rb = b.recognize(frame), rc = c.recognize(frame);
    ASSERT_EQ(ra.classified, rb.classified) << name;
    if (!ra.classified) continue;
    EXPECT_EQ(rb.hand_quick_read, urgr::QuickRead::kNone);
    if (ra.hand_quick_read == urgr::QuickRead::kAnswered) {
      ++answered;
      EXPECT_GE(rc.scores.confidence, with_quick.hand_quick_min_confidence) << name;
      expectSameScores(ra.scores, rc.scores);
      EXPECT_EQ(ra.hand_region, rc.hand_region) << name;
    } else {
      ASSERT_EQ(ra.hand_quick_read, urgr::QuickRead::kPassedOn) << name;
      ++passed_on;
      EXPECT_LT(rc.scores.confidence, with_quick.hand_quick_min_confidence) << name;
      expectSameScores(ra.scores, rb.scores);
      EXPECT_EQ(ra.hand_region, rb.hand_region) << name;
      // What a passed-on frame costs (both reads) is the benchmark's to show: a timing here fails on a
      // loaded machine.
    }
  }
  EXPECT_GT(answered, 0);
  EXPECT_GT(passed_on, 0);
  RecordProperty("answered", answered);
  RecordProperty("passed_on", passed_on);
}

TEST(HandQuickRead, BadQuickReadSettingsAreRefusedNamingWhatIsWrong) {
  const urgr::ModelSelection shipped = urgr::selectModels(kShippedModels.string(), {});
  urgr::RecognizerConfig good;
  shipped.applyTo(good);
  ASSERT_NO_THROW(good.validate());
  for (const double bad : {0.0, -0.5, 1.5, std::nan("")}) {
    urgr::RecognizerConfig config = good;
    config.hand_quick_min_confidence = bad;
    const std::string error = errorOf([&] { config.validate(); });
    EXPECT_NE(error.find("hand_quick_min_confidence"), std::string::npos) << bad << ": " << error;
  }
  urgr::RecognizerConfig one_file = good;
  one_file.hand_quick_classifier_model = "";
  EXPECT_NE(errorOf([&] { one_file.validate(); }).find("needs both"), std::string::npos);
  urgr::RecognizerConfig no_hand_stage = good;
  no_hand_stage.hand_locator_model = no_hand_stage.hand_classifier_model = "";
  EXPECT_NE(errorOf([&] { no_hand_stage.validate(); }).find("no hand stage"), std::string::npos);
  // A quick pair that reads another person crop than the full pair (the test pair: 32 px) is refused
  // at start-up, naming both.
  urgr::RecognizerConfig other_crop = good;
  other_crop.hand_quick_locator_model = kLocator;
  other_crop.hand_quick_classifier_model = kClassifier;
  const std::string error = errorOf([&] { urgr::Recognizer recognizer(other_crop); });
  EXPECT_NE(error.find("another person crop"), std::string::npos) << error;
  EXPECT_NE(error.find(kLocator), std::string::npos) << error;
}
