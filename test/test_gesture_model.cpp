// The gesture model seam (gesture_model.hpp): the recognizer makes its gesture model from the crop
// model's sidecar kind, and a model registered the way the built-in ones are is run by it unchanged.
#include <filesystem>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "file_helpers.hpp"
// Every group's umbrella header, so that each compiles on its own terms (and with the others).
#include "urgr/behavior.hpp"
#include "urgr/common.hpp"
#include "urgr/data.hpp"
#include "urgr/models.hpp"
#include "urgr/perception.hpp"
#include "urgr/robot.hpp"

namespace {

namespace fs = std::filesystem;
const fs::path kTestModels = URGR_TEST_MODELS_DIR;

// A test double: reads thumbs-up at 0.9 on every crop of the size its sidecar names, and says so.
class ConstantThumbsUp : public urgr::GestureModel {
 public:
  explicit ConstantThumbsUp(const urgr::GestureModelFiles& files)
      : sidecar_(urgr::ModelSidecar::load(urgr::ModelSidecar::pathFor(files.crop_model))) {}
  cv::Size personCropSize() const override { return {sidecar_.input.width, sidecar_.input.height}; }
  std::optional<double> cropRatio() const override { return 4.0; }
  urgr::GestureReading read(const urgr::GestureInput& input) override {
    EXPECT_EQ(input.person_crop.size(), personCropSize()) << "the recognizer crops to the model's size";
    ++reads;
    urgr::GestureReading reading;
    reading.scores.probabilities.fill(0.02f);
    reading.scores.probabilities[static_cast<std::size_t>(urgr::gestureId(urgr::Gesture::ThumbsUp))] = 0.9f;
    reading.scores.gesture = urgr::Gesture::ThumbsUp;
    reading.scores.confidence = 0.9f;
    return reading;
  }
  std::unique_ptr<urgr::GestureGuess> makeGuess() const override { return nullptr; }
  std::string describe() const override { return "constant thumbs-up (test double)"; }
  static inline int reads = 0;

 private:
  urgr::ModelSidecar sidecar_;
};

}  // namespace

URGR_REGISTER_GESTURE_MODEL("test_constant_thumbs_up", [](const urgr::GestureModelFiles& files)
                                                           -> std::unique_ptr<urgr::GestureModel> {
  return std::make_unique<ConstantThumbsUp>(files);
})

namespace {

// A copy of the test GViT whose sidecar names `kind` (the ONNX bytes unchanged: its sha256 holds).
fs::path modelOfKind(const urgr_test::TempDir& dir, const std::string& kind) {
  fs::copy_file(kTestModels / "gvit.onnx", dir.path / "model.onnx");
  nlohmann::json sidecar = nlohmann::json::parse(urgr_test::readBytes(kTestModels / "gvit.json"));
  sidecar["onnx"] = "model.onnx";
  sidecar["output"]["kind"] = kind;
  urgr_test::writeBytes(dir.path / "model.json", sidecar.dump(2));
  return dir.path / "model.onnx";
}

// The files of a gesture model without a quick read.
urgr::GestureModelFiles filesOf(const std::string& crop_model, const std::string& second_model) {
  urgr::GestureModelFiles files;
  files.crop_model = crop_model;
  files.second_model = second_model;
  return files;
}

TEST(GestureModel, TheBuiltInModelsAreRegisteredByTheirSidecarKinds) {
  const std::vector<std::string> kinds = urgr::gestureModelKinds();
  for (const char* kind : {"class_logits", "class_probabilities", "hand_heatmap", "test_constant_thumbs_up"}) {
    EXPECT_NE(std::find(kinds.begin(), kinds.end(), kind), kinds.end()) << kind;
  }
  const auto classifier = urgr::makeGestureModel(filesOf((kTestModels / "gvit.onnx").string(), ""));
  EXPECT_FALSE(classifier->readsHandCentre());
  const auto hand = urgr::makeGestureModel(filesOf((kTestModels / "hand_locator.onnx").string(),
                                            (kTestModels / "hand_classifier.onnx").string()));
  EXPECT_TRUE(hand->readsHandCentre());
  EXPECT_NE(hand->describe().find("hand_classifier.onnx"), std::string::npos) << hand->describe();
}

TEST(GestureModel, AModelRegisteredLikeTheBuiltInOnesRunsInTheRecognizer) {
  urgr_test::TempDir dir;
  urgr::RecognizerConfig config;
  config.classifier_model = modelOfKind(dir, "test_constant_thumbs_up").string();
  urgr::Recognizer recognizer(config);
  EXPECT_DOUBLE_EQ(recognizer.cropRatio(), 4.0) << "the crop rule's a comes from the model";
  cv::Mat frame(120, 80, CV_8UC3, cv::Scalar(40, 90, 160));
  const int before = ConstantThumbsUp::reads;
  const urgr::Recognition r = recognizer.recognize(frame);
  EXPECT_EQ(ConstantThumbsUp::reads, before + 1);
  ASSERT_TRUE(r.classified);
  EXPECT_EQ(r.scores.gesture, urgr::Gesture::ThumbsUp);
  EXPECT_FLOAT_EQ(r.scores.confidence, 0.9f);
  EXPECT_FALSE(r.hand_located);
  bool described = false;
  for (const auto& line : recognizer.describeStages()) described |= line.find("constant thumbs-up") != std::string::npos;
  EXPECT_TRUE(described);
}

TEST(GestureModel, AnUnknownKindOrATwiceRegisteredOneIsAnError) {
  urgr_test::TempDir dir;
  urgr::RecognizerConfig config;
  config.classifier_model = modelOfKind(dir, "no_such_gesture_model").string();
  const std::string error = urgr_test::errorOf([&] { urgr::Recognizer r(config); });
  EXPECT_NE(error.find("no_such_gesture_model"), std::string::npos) << error;
  EXPECT_NE(error.find("hand_heatmap"), std::string::npos) << "names the known kinds: " << error;
  EXPECT_THROW(urgr::registerGestureModel("hand_heatmap", [](const urgr::GestureModelFiles&) {
                 return std::unique_ptr<urgr::GestureModel>();
               }), urgr::Error);
  EXPECT_THROW(urgr::registerGestureModel("", nullptr), urgr::Error);
  config.classifier_model = (dir.path / "missing.onnx").string();
  EXPECT_NE(urgr_test::errorOf([&] { urgr::Recognizer r(config); }).find("missing.onnx"), std::string::npos);
}

TEST(GestureModel, TheHandStageNeedsItsSecondModel) {
  const std::string error = urgr_test::errorOf(
      [&] { urgr::makeGestureModel(filesOf((kTestModels / "hand_locator.onnx").string(), "")); });
  EXPECT_NE(error.find("hand_classifier_model"), std::string::npos) << error;
  const std::string two = urgr_test::errorOf([&] {
    urgr::makeGestureModel(filesOf((kTestModels / "gvit.onnx").string(), (kTestModels / "hand_classifier.onnx").string()));
  });
  EXPECT_NE(two.find("belongs to the hand stage"), std::string::npos) << two;
}

}  // namespace
