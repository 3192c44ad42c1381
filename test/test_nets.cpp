// Parity of the C++ runtime with the Python training side: the crop rule and the degradation
// against fixtures written by training/tools/make_parity_fixtures.py, and HQ-Net / GViT outputs
// against the PyTorch outputs stored when each model was exported (make_test_models.py for the test
// suite's own models; export_onnx.py for the shipped ones, whose fixtures sit in test/fixtures/nets).
#include <cmath>
#include <filesystem>
#include <fstream>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>
#include <opencv2/imgcodecs.hpp>

#include "parity_helpers.hpp"
#include "urgr/perception/crop.hpp"
#include "urgr/perception/degradation.hpp"
#include "urgr/perception/gesture_classifier.hpp"
#include "urgr/perception/super_resolver.hpp"

namespace {

namespace fs = std::filesystem;
using urgr_test::maxAbsDiff;
using urgr_test::sha256Of;
using nlohmann::json;

const fs::path kFixtures = fs::path(URGR_SOURCE_DIR) / "test" / "fixtures" / "nets";

json readJson(const fs::path& path) {
  std::ifstream in(path);
  EXPECT_TRUE(in.good()) << path;
  return json::parse(in);
}

std::vector<float> readFloats(const fs::path& path) {
  std::ifstream in(path, std::ios::binary);
  EXPECT_TRUE(in.good()) << path;
  std::vector<float> values;
  float v;
  while (in.read(reinterpret_cast<char*>(&v), sizeof v)) values.push_back(v);  // little-endian host
  return values;
}

// Where parity fixtures live beside a model they match: the test models always; the shipped models
// when their fixture's hash matches (a model replaced without new fixtures is reported, not skipped).
struct ParityCase {
  fs::path model;
  fs::path fixture;
};

std::vector<ParityCase> parityCases(const std::string& name) {
  std::vector<ParityCase> cases;
  cases.push_back({fs::path(URGR_TEST_MODELS_DIR) / (name + ".onnx"), fs::path(URGR_TEST_MODELS_DIR) / (name + "_parity.json")});
  const fs::path shipped = fs::path(URGR_SOURCE_DIR) / "models" / (name + ".onnx");
  if (fs::exists(shipped)) cases.push_back({shipped, kFixtures / (name + "_parity.json")});
  return cases;
}

TEST(CropParity, MatchesThePythonCropRule) {
  const json fixture = readJson(kFixtures / "crop_cases.json");
  ASSERT_GE(fixture["cases"].size(), 5u);
  for (const auto& c : fixture["cases"]) {
    const auto b = c["person_box"].get<std::vector<float>>();
    const auto f = c["frame"].get<std::vector<int>>();
    const auto want = c["crop_rect"].get<std::vector<int>>();
    const cv::Rect got = urgr::cropRegion(cv::Rect2f(b[0], b[1], b[2], b[3]), cv::Size(f[0], f[1]), c["a"].get<double>());
    EXPECT_EQ(got, cv::Rect(want[0], want[1], want[2], want[3])) << c.dump();
  }
}

TEST(DegradationParity, BitExactWithTraining) {
  const json fixture = readJson(kFixtures / "degradation.json");
  const cv::Mat input = cv::imread((kFixtures / fixture["input_png"].get<std::string>()).string(), cv::IMREAD_COLOR);
  ASSERT_FALSE(input.empty());
  for (const auto& [quality, png] : fixture["outputs_by_jpeg_quality"].items()) {
    const cv::Mat expected = cv::imread((kFixtures / png.get<std::string>()).string(), cv::IMREAD_COLOR);
    const cv::Mat got = urgr::degrade(input, std::stoi(quality));
    ASSERT_EQ(got.size(), expected.size());
    EXPECT_EQ(cv::norm(got, expected, cv::NORM_INF), 0) << "quality " << quality;
    EXPECT_GT(cv::norm(got, input, cv::NORM_INF), 0) << "the degradation changes the image";
  }
  EXPECT_THROW(urgr::degrade(input, 0), std::exception);
  EXPECT_THROW(urgr::degrade(cv::Mat(), 50), std::exception);
}

TEST(NetParity, GVitMatchesPyTorch) {
  for (const auto& c : parityCases("gvit")) {
    SCOPED_TRACE(c.model.string());
    ASSERT_TRUE(fs::exists(c.fixture)) << "no parity fixture for " << c.model;
    const json fixture = readJson(c.fixture);
    ASSERT_EQ(fixture["onnx_sha256"].get<std::string>(), sha256Of(c.model)) << "the fixture belongs to another export";
    const double tolerance = fixture["tolerance_max_abs"].get<double>();
    ASSERT_GT(fixture["attention_scale_sensitivity"].get<double>(), 10 * tolerance)
        << "attention too uniform: a dropped scale would pass unnoticed";
    urgr::GestureClassifier classifier(c.model.string());
    const cv::Mat crop = cv::imread((c.fixture.parent_path() / fixture["input_png"].get<std::string>()).string(), cv::IMREAD_COLOR);
    ASSERT_FALSE(crop.empty());
    const auto logits = classifier.rawScores(crop);
    const auto expected = fixture["output"]["logits"].get<std::vector<float>>();
    ASSERT_EQ(logits.size(), expected.size());
    double worst = 0;
    for (std::size_t i = 0; i < logits.size(); ++i) worst = std::max(worst, std::abs(double(logits[i]) - expected[i]));
    std::cout << "gvit parity " << c.model.filename() << ": max abs diff " << worst << "\n";
    EXPECT_LE(worst, tolerance);
    EXPECT_EQ(std::string(urgr::gestureName(classifier.classify(crop).gesture)), fixture["output"]["class"].get<std::string>());
  }
}

TEST(NetParity, HqNetMatchesPyTorch) {
  for (const auto& c : parityCases("hqnet")) {
    SCOPED_TRACE(c.model.string());
    ASSERT_TRUE(fs::exists(c.fixture)) << "no parity fixture for " << c.model;
    const json fixture = readJson(c.fixture);
    const fs::path dir = c.fixture.parent_path();
    ASSERT_EQ(fixture["onnx_sha256"].get<std::string>(), sha256Of(c.model)) << "the fixture belongs to another export";
    const double tolerance = fixture["tolerance_max_abs"].get<double>();
    ASSERT_GT(fixture["attention_scale_sensitivity"].get<double>(), 10 * tolerance)
        << "attention too uniform: a dropped scale would pass unnoticed";
    urgr::SuperResolver hqnet(c.model.string());
    const cv::Mat crop = cv::imread((dir / fixture["input_png"].get<std::string>()).string(), cv::IMREAD_COLOR);
    ASSERT_FALSE(crop.empty());

    // The edge image is computed outside the graph, so it must match exactly.
    const cv::Mat edges_png = cv::imread((dir / fixture["edges_png"].get<std::string>()).string(), cv::IMREAD_GRAYSCALE);
    const auto& canny = hqnet.sidecar().raw["preprocess"]["canny"];
    urgr::CannySpec spec{canny.value("input", "edges"), canny["gaussian_sigma"], canny["low"], canny["high"]};
    const cv::Mat edges = urgr::SuperResolver::cannyBlob(crop, spec);
    const cv::Mat edges_2d(edges.size[2], edges.size[3], CV_32F, const_cast<float*>(edges.ptr<float>()));
    cv::Mat edges_u8;
    edges_2d.convertTo(edges_u8, CV_8U, 255);
    EXPECT_EQ(cv::norm(edges_u8, edges_png, cv::NORM_INF), 0);
    EXPECT_EQ(cv::countNonZero(edges_u8), fixture["edges_nonzero"].get<int>());

    const auto outputs = hqnet.forwardTensors(crop);
    ASSERT_EQ(outputs.size(), 2u) << "restored + attention";
    const double restored = maxAbsDiff(outputs[0], readFloats(dir / fixture["output"]["raw_f32_le"].get<std::string>()));
    const double attention = maxAbsDiff(outputs[1], readFloats(dir / fixture["attention"]["raw_f32_le"].get<std::string>()));
    std::cout << "hqnet parity " << c.model.filename() << ": max abs diff restored " << restored << ", attention " << attention << "\n";
    EXPECT_LE(restored, tolerance);
    EXPECT_LE(attention, tolerance);

    const cv::Mat pixels = cv::imread((dir / fixture["output"]["pixels_png"].get<std::string>()).string(), cv::IMREAD_COLOR);
    EXPECT_LE(cv::norm(hqnet.enhance(crop), pixels, cv::NORM_INF), 1) << "rounding may differ by one level";
  }
}

}  // namespace
