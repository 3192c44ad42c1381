#include <fstream>

#include <gtest/gtest.h>

#include "urgr/common/error.hpp"
#include "urgr/models/model_sidecar.hpp"

namespace {

const char* kValid = R"({
  "format": "urgr-model-sidecar", "version": 1, "model": "gvit", "onnx": "gvit.onnx",
  "input": {"name": "image", "width": 4, "height": 2, "channels": 3, "color_order": "RGB",
            "layout": "NCHW", "scale": 0.00392156862745098, "mean": [0.5, 0.25, 0], "std": [0.5, 0.25, 2]},
  "output": {"names": ["logits"], "kind": "class_logits"},
  "classes": ["stop", "none", "pointing", "thumbs_down", "thumbs_up", "beckoning"],
  "crop": {"rule": "diag_over_a", "a": 6.5}
})";

std::string replaced(std::string text, const std::string& from, const std::string& to) {
  const auto at = text.find(from);
  EXPECT_NE(at, std::string::npos) << from;
  return text.replace(at, from.size(), to);
}

std::string errorOf(const std::string& text) {
  try {
    urgr::ModelSidecar::parse(text, "test.json");
  } catch (const urgr::Error& e) {
    return e.what();
  }
  return "";
}

TEST(ModelSidecar, ReadsEveryContractField) {
  const auto s = urgr::ModelSidecar::parse(kValid, "test.json");
  EXPECT_EQ(s.model, "gvit");
  EXPECT_EQ(s.input.name, "image");
  EXPECT_EQ(s.input.width, 4);
  EXPECT_EQ(s.input.height, 2);
  EXPECT_EQ(s.input.color_order, urgr::ColorOrder::Rgb);
  EXPECT_EQ(s.output_kind, "class_logits");
  ASSERT_EQ(s.classes.size(), 6u);
  EXPECT_EQ(s.classes[0], urgr::Gesture::Stop);  // model order, not message order
  EXPECT_EQ(s.classes[1], urgr::Gesture::None);
  ASSERT_TRUE(s.crop_a);
  EXPECT_DOUBLE_EQ(*s.crop_a, 6.5);
}

TEST(ModelSidecar, OnnxPathIsResolvedBesideTheSidecar) {
  const std::string dir = ::testing::TempDir();
  const std::string path = dir + "/sidecar_test.json";
  std::ofstream(path) << kValid;
  const auto s = urgr::ModelSidecar::load(path);
  EXPECT_EQ(s.onnx_file, dir + "/gvit.onnx");
  EXPECT_EQ(urgr::ModelSidecar::pathFor("/a/b/gvit.onnx"), "/a/b/gvit.json");
  EXPECT_EQ(urgr::ModelSidecar::pathFor("/a.b/model"), "/a.b/model.json");
}

TEST(ModelSidecar, BlobIsNormalisedInTheModelsColourOrder) {
  const auto s = urgr::ModelSidecar::parse(kValid, "test.json");
  cv::Mat bgr(2, 4, CV_8UC3, cv::Scalar(0, 0, 0));
  bgr.at<cv::Vec3b>(1, 3) = cv::Vec3b(255, 51, 102);  // B=255 G=51 R=102
  const cv::Mat blob = s.makeBlob(bgr);
  ASSERT_EQ(blob.dims, 4);
  EXPECT_EQ(blob.size[1], 3);
  auto at = [&](int c, int y, int x) { return blob.ptr<float>(0, c)[y * 4 + x]; };
  // RGB order: channel 0 is red. x = (p/255 - mean) / std.
  EXPECT_NEAR(at(0, 1, 3), (102 / 255.0 - 0.5) / 0.5, 1e-6);
  EXPECT_NEAR(at(1, 1, 3), (51 / 255.0 - 0.25) / 0.25, 1e-6);
  EXPECT_NEAR(at(2, 1, 3), (255 / 255.0 - 0.0) / 2.0, 1e-6);
  EXPECT_NEAR(at(0, 0, 0), -1.0, 1e-6);
}

TEST(ModelSidecar, BlobRejectsWrongImages) {
  const auto s = urgr::ModelSidecar::parse(kValid, "test.json");
  EXPECT_THROW(s.makeBlob(cv::Mat()), urgr::Error);
  EXPECT_THROW(s.makeBlob(cv::Mat(2, 4, CV_8UC1, cv::Scalar(0))), urgr::Error);
  EXPECT_THROW(s.makeBlob(cv::Mat(2, 4, CV_16UC3, cv::Scalar(0))), urgr::Error);
}

TEST(ModelSidecar, BadDocumentsNameTheFileAndTheField) {
  EXPECT_NE(errorOf("{not json").find("test.json"), std::string::npos);
  EXPECT_NE(errorOf("[]").find("object"), std::string::npos);
  EXPECT_NE(errorOf(replaced(kValid, "\"urgr-model-sidecar\"", "\"other\"")).find("format"), std::string::npos);
  EXPECT_NE(errorOf(replaced(kValid, "\"version\": 1", "\"version\": 2")).find("version"), std::string::npos);
  EXPECT_NE(errorOf(replaced(kValid, "\"width\": 4", "\"width\": -4")).find("input.width"), std::string::npos);
  EXPECT_NE(errorOf(replaced(kValid, "\"width\": 4", "\"width\": \"4\"")).find("input.width"), std::string::npos);
  for (const std::string bad : {"0", "-1", "\"1\"", "1.5"}) {
    EXPECT_NE(errorOf(replaced(kValid, "\"width\": 4", "\"max_batch\": " + bad + ", \"width\": 4")).find("input.max_batch"),
              std::string::npos) << bad;
  }
  EXPECT_EQ(urgr::ModelSidecar::parse(replaced(kValid, "\"width\": 4", "\"max_batch\": 1, \"width\": 4"), "t").input.max_batch, 1);
  EXPECT_EQ(urgr::ModelSidecar::parse(kValid, "t").input.max_batch, 0);
  EXPECT_NE(errorOf(replaced(kValid, "\"RGB\"", "\"RGBA\"")).find("color_order"), std::string::npos);
  EXPECT_NE(errorOf(replaced(kValid, "[0.5, 0.25, 2]", "[0.5, 0, 2]")).find("std"), std::string::npos);
  EXPECT_NE(errorOf(replaced(kValid, "[0.5, 0.25, 0]", "[0.5, 0.25]")).find("mean"), std::string::npos);
  EXPECT_NE(errorOf(replaced(kValid, "\"beckoning\"", "\"waving\"")).find("waving"), std::string::npos);
  EXPECT_NE(errorOf(replaced(kValid, "\"a\": 6.5", "\"a\": 0")).find("crop.a"), std::string::npos);
  EXPECT_NE(errorOf(replaced(kValid, "\"model\": \"gvit\",", "")).find("model"), std::string::npos);
  EXPECT_NE(errorOf(replaced(kValid, "\"model\": \"gvit\"", "\"model\": 3")).find("wrong type"), std::string::npos);
}

TEST(ModelSidecar, MissingFileIsAClearError) {
  try {
    urgr::ModelSidecar::load("/nonexistent/dir/model.json");
    FAIL() << "no exception";
  } catch (const urgr::Error& e) {
    EXPECT_NE(std::string(e.what()).find("/nonexistent/dir/model.json"), std::string::npos);
  }
}

}  // namespace
