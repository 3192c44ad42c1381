// The person detector's decoder seam: a test double decoder, registered by its output kind exactly as
// the NanoDet decoder is, runs behind PersonDetector on the shipped graph; the registry names the
// known kinds when a sidecar asks for another.
#include <algorithm>
#include <filesystem>
#include <fstream>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "file_helpers.hpp"
#include "urgr/perception/detector_decoder.hpp"
#include "urgr/common/error.hpp"
#include "urgr/perception/person_detector.hpp"

namespace {

namespace fs = std::filesystem;
using urgr_test::errorOf;

constexpr const char* kDoubleKind = "urgr_test_middle_half";
const std::string kModel = std::string(URGR_SOURCE_DIR) + "/models/person_detector.onnx";

// Reads the one graph output its sidecar names ("output.reads", a [1, cells, classes] tensor on the
// grid of "output.stride") and reports one person over the middle half of the net input, scored by
// "output.score". It checks the tensor against the geometry it is given, so a detector that passed
// the wrong net size or no output fails here.
class MiddleHalfDecoder : public urgr::DetectorDecoder {
 public:
  explicit MiddleHalfDecoder(const urgr::ModelSidecar& sidecar) {
    const nlohmann::json& output = sidecar.raw.at("output");
    if (!output.contains("reads")) throw urgr::Error("test double sidecar " + sidecar.path + ": no \"output.reads\"");
    outputs_ = {output["reads"].get<std::string>()};
    stride_ = output.value("stride", 0);
    score_ = output.value("score", 0.0f);
  }
  const std::vector<std::string>& outputNames() const override { return outputs_; }
  std::vector<urgr::DetectorCandidate> decode(const std::vector<cv::Mat>& outputs,
                                              const urgr::DetectorInputGeometry& geometry,
                                              float score_threshold) const override {
    const int cells = (geometry.net_input.width / stride_) * (geometry.net_input.height / stride_);
    if (outputs.size() != 1 || outputs[0].dims != 3 || outputs[0].size[1] != cells) {
      throw urgr::Error("test double: the output does not match a " + std::to_string(geometry.net_input.width) +
                        " px input at stride " + std::to_string(stride_));
    }
    if (score_ < score_threshold) return {};
    const double w = geometry.net_input.width, h = geometry.net_input.height;
    return {{cv::Rect2d(w / 4, h / 4, w / 2, h / 2), score_}};
  }

 private:
  std::vector<std::string> outputs_;
  int stride_ = 0;
  float score_ = 0;
};

URGR_REGISTER_DETECTOR_DECODER(kDoubleKind, [](const urgr::ModelSidecar& sidecar) -> std::unique_ptr<urgr::DetectorDecoder> {
  return std::make_unique<MiddleHalfDecoder>(sidecar);
})

/// The shipped graph beside a copy of its sidecar whose "output" block is `output`.
struct DetectorWithOutput {
  urgr_test::TempDir dir{"urgr_decoder_"};
  std::string onnx;
  explicit DetectorWithOutput(const nlohmann::json& output) {
    std::ifstream in(std::string(URGR_SOURCE_DIR) + "/models/person_detector.json");
    nlohmann::json doc = nlohmann::json::parse(in);
    doc["output"] = output;
    std::ofstream(dir.path / "person_detector.json") << doc.dump(2);
    fs::create_symlink(kModel, dir.path / "person_detector.onnx");
    onnx = (dir.path / "person_detector.onnx").string();
  }
};

nlohmann::json doubleOutput(float score = 0.6f, const std::string& reads = "cls_stride32") {
  return {{"names", {reads}}, {"kind", kDoubleKind}, {"reads", reads}, {"stride", 32}, {"score", score}};
}

TEST(DetectorDecoder, TheRegistryKnowsTheNanodetDecoderAndTheTestDouble) {
  const auto kinds = urgr::detectorDecoderKinds();
  EXPECT_NE(std::find(kinds.begin(), kinds.end(), "nanodet_gfl"), kinds.end());
  EXPECT_NE(std::find(kinds.begin(), kinds.end(), kDoubleKind), kinds.end());
  EXPECT_TRUE(std::is_sorted(kinds.begin(), kinds.end()));
}

TEST(DetectorDecoder, PersonDetectorRunsTheDecoderItsSidecarNames) {
  DetectorWithOutput model(doubleOutput());
  urgr::PersonDetector detector(model.onnx, urgr::PersonDetectorOptions{});
  const cv::Mat frame(480, 640, CV_8UC3, cv::Scalar::all(100));
  const auto found = detector.detect(frame);
  ASSERT_EQ(found.size(), 1u);
  // The middle half of the net input is the middle half of the frame, whatever the stretch.
  EXPECT_EQ(found[0].box, cv::Rect2f(160, 120, 320, 240));
  EXPECT_FLOAT_EQ(found[0].score, 0.6f);
  // In a region, the box lands in frame pixels.
  const auto in = detector.detectIn(frame, cv::Rect(100, 40, 200, 400));
  ASSERT_EQ(in.size(), 1u);
  EXPECT_EQ(in[0].box, cv::Rect2f(150, 140, 100, 200));
  // The score threshold still applies to what the decoder reports.
  EXPECT_TRUE(detector.detectIn(frame, cv::Rect(0, 0, 640, 480), 0.7f).empty());
}

TEST(DetectorDecoder, TheDecoderSeesTheNetInputActuallyUsed) {
  DetectorWithOutput model(doubleOutput());
  urgr::PersonDetectorOptions options;
  options.input_size = 320;
  urgr::PersonDetector detector(model.onnx, options);
  detector.prepareInputSize(256);
  const cv::Mat frame(480, 640, CV_8UC3, cv::Scalar::all(100));
  EXPECT_EQ(detector.detect(frame).at(0).box, cv::Rect2f(160, 120, 320, 240));
  EXPECT_EQ(detector.detectIn(frame, cv::Rect(0, 0, 640, 480), 0.5f, 256).at(0).box, cv::Rect2f(160, 120, 320, 240));
}

TEST(DetectorDecoder, AnOutputTheGraphLacksIsAnErrorNamingIt) {
  DetectorWithOutput model(doubleOutput(0.6f, "no_such_output"));
  const std::string message = errorOf([&] { urgr::PersonDetector(model.onnx, urgr::PersonDetectorOptions{}); });
  EXPECT_NE(message.find("no_such_output"), std::string::npos) << message;
}

TEST(DetectorDecoder, AnUnknownKindIsAnErrorNamingTheKnownKinds) {
  DetectorWithOutput model({{"names", {"cls_stride8"}}, {"kind", "yolo_v8"}});
  const std::string message = errorOf([&] { urgr::PersonDetector(model.onnx, urgr::PersonDetectorOptions{}); });
  EXPECT_NE(message.find("\"yolo_v8\""), std::string::npos) << message;
  EXPECT_NE(message.find("known kinds: nanodet_gfl"), std::string::npos) << message;
  EXPECT_NE(message.find(kDoubleKind), std::string::npos) << message;
  EXPECT_NE(message.find("person_detector.json"), std::string::npos) << message;
}

TEST(DetectorDecoder, AKindRegisteredTwiceOrEmptyIsAnError) {
  const auto factory = [](const urgr::ModelSidecar& sidecar) -> std::unique_ptr<urgr::DetectorDecoder> {
    return std::make_unique<MiddleHalfDecoder>(sidecar);
  };
  const std::string twice = errorOf([&] { urgr::registerDetectorDecoder(kDoubleKind, factory); });
  EXPECT_NE(twice.find(kDoubleKind), std::string::npos) << twice;
  EXPECT_NE(errorOf([&] { urgr::registerDetectorDecoder("", factory); }), "");
  EXPECT_NE(errorOf([&] { urgr::registerDetectorDecoder("urgr_test_no_factory", nullptr); }), "");
}

}  // namespace
