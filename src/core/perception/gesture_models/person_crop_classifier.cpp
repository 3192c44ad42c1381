// The paper's reading: one classifier (GViT or a baseline) on the whole person crop.
#include <chrono>

#include "urgr/perception/crop.hpp"
#include "urgr/common/error.hpp"
#include "urgr/common/stopwatch.hpp"
#include "urgr/perception/gesture_model.hpp"

namespace urgr {
namespace {


class PersonCropGuess : public GestureGuess {
 public:
  explicit PersonCropGuess(const std::string& onnx) : classifier_(onnx) {}
  double gesturing(const cv::Mat& bgr, const cv::Rect2f& box, double crop_ratio) override {
    const GestureScores scores = classifier_.classify(cropUser(bgr, box, classifier_.inputSize(), crop_ratio));
    return 1.0 - scores.probabilities[static_cast<std::size_t>(gestureId(Gesture::None))];
  }

 private:
  GestureClassifier classifier_;
};

class PersonCropClassifier : public GestureModel {
 public:
  explicit PersonCropClassifier(const GestureModelFiles& files) : files_(files), classifier_(files.crop_model) {
    if (!files.second_model.empty()) {
      throw Error("gesture model " + files.crop_model + " reads the person crop alone; a second model (" +
                  files.second_model + ") belongs to the hand stage");
    }
  }
  cv::Size personCropSize() const override { return classifier_.inputSize(); }
  std::optional<double> cropRatio() const override { return classifier_.sidecar().crop_a; }
  GestureReading read(const GestureInput& input) override {
    GestureReading reading;
    const auto start = std::chrono::steady_clock::now();
    reading.scores = classifier_.classify(input.person_crop);
    reading.classify_ms = millisecondsSince(start);
    return reading;
  }
  std::unique_ptr<GestureGuess> makeGuess() const override {
    return std::make_unique<PersonCropGuess>(files_.crop_model);
  }
  std::string describe() const override {
    return files_.crop_model + " (whole person crop" + (classifier_.mirrorRead() ? ", mean with its mirror image" : "") +
           ")";
  }

 private:
  GestureModelFiles files_;
  GestureClassifier classifier_;
};

std::unique_ptr<GestureModel> makePersonCropClassifier(const GestureModelFiles& files) {
  return std::make_unique<PersonCropClassifier>(files);
}

}  // namespace
}  // namespace urgr

URGR_REGISTER_GESTURE_MODEL("class_logits", urgr::makePersonCropClassifier)
URGR_REGISTER_GESTURE_MODEL("class_probabilities", urgr::makePersonCropClassifier)
