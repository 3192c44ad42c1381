// The hand stage (hand_stage.hpp): the locator finds the hand on the person crop, the hand classifier
// reads a square of the full-resolution frame there (or where the pose puts the hand).
#include <chrono>
#include <optional>
#include <sstream>

#include "urgr/perception/crop.hpp"
#include "urgr/common/error.hpp"
#include "urgr/common/stopwatch.hpp"
#include "urgr/perception/gesture_model.hpp"

namespace urgr {
namespace {


// The locator's own person-crop guess, plain read: a tenth of the whole stage's cost.
class LocatorGuess : public GestureGuess {
 public:
  explicit LocatorGuess(const std::string& onnx) : onnx_(onnx), locator_(onnx) {}
  double gesturing(const cv::Mat& bgr, const cv::Rect2f& box, double crop_ratio) override {
    const cv::Mat crop = cropUser(bgr, box, locator_.inputSize(), crop_ratio);
    const HandLocation guess = locator_.locate(crop, cropRegion(box, bgr.size(), crop_ratio));
    const GestureScores scores = scoresFromOutput(guess.person_logits, locator_.sidecar().classes, true, onnx_);
    return 1.0 - scores.probabilities[static_cast<std::size_t>(gestureId(Gesture::None))];
  }

 private:
  std::string onnx_;
  HandLocator locator_;
};

// The quick read's pair, read without its mirror image, checked to read what the full pair reads: the
// same person crop (size and crop rule) and a hand square of the same rule, so that the frame part
// kept for the full pair serves both. Its files and threshold were checked with the rest of the
// recognizer's configuration (RecognizerConfig::validate).
std::optional<HandStage> quickStage(const GestureModelFiles& files, const HandStage& full) {
  if (files.quick_crop_model.empty()) return std::nullopt;
  HandStage quick(files.quick_crop_model, files.quick_second_model, MirrorRead::kOff);
  const HandLocator& q = quick.locator();
  const HandLocator& f = full.locator();
  const bool same_crop = q.inputSize() == f.inputSize() && q.sidecar().crop_a == f.sidecar().crop_a &&
                         q.trainedBehindHqNet() == f.trainedBehindHqNet();
  const bool same_hand = quick.classifier().sideOverBoxHeight() == full.classifier().sideOverBoxHeight();
  if (!same_crop || !same_hand) {
    throw Error("hand stage: the quick read " + files.quick_crop_model + " reads another " +
                (same_crop ? "hand crop" : "person crop (size, crop rule or HQ-Net front)") + " than " +
                files.crop_model + ": export the quick pair with the same crop rules");
  }
  return quick;
}

class HandStageModel : public GestureModel {
 public:
  explicit HandStageModel(const GestureModelFiles& files)
      : files_(files),
        stage_(checked(files).crop_model, files.second_model, files.mirror_read),
        quick_(quickStage(files, stage_)) {}
  cv::Size personCropSize() const override { return stage_.locator().inputSize(); }
  std::optional<double> cropRatio() const override { return stage_.locator().sidecar().crop_a; }
  bool trainedBehindHqNet() const override { return stage_.locator().trainedBehindHqNet(); }
  bool readsHandCentre() const override { return true; }
  FramePart keepFramePart(const cv::Mat& frame, const cv::Rect& crop_region, double box_height) const override {
    return stage_.keepFramePart(frame, crop_region, box_height);
  }
  GestureReading read(const GestureInput& input) override {
    if (input.frame_part == nullptr) throw Error("hand stage: read() needs the frame part keepFramePart() kept");
    if (!quick_) return readWith(stage_, input);
    GestureReading quick = readWith(*quick_, input);
    if (quick.scores.confidence >= files_.quick_min_confidence) {
      quick.quick_read = QuickRead::kAnswered;
      return quick;
    }
    GestureReading full = readWith(stage_, input);
    full.quick_read = QuickRead::kPassedOn;
    full.locate_ms += quick.locate_ms;  // the frame paid for both reads
    full.classify_ms += quick.classify_ms;
    return full;
  }
  std::unique_ptr<GestureGuess> makeGuess() const override { return std::make_unique<LocatorGuess>(files_.crop_model); }
  std::string describe() const override {
    if (!quick_) return stage_.describe();
    std::ostringstream line;
    line << stage_.describe() << "; first a quick read (answers when its top probability is at least "
         << files_.quick_min_confidence << "): " << quick_->describe();
    return line.str();
  }

 private:
  static GestureReading readWith(HandStage& stage, const GestureInput& input) {
    GestureReading reading;
    auto start = std::chrono::steady_clock::now();
    const LocatedHand hand = stage.locateHand(input.person_crop, input.crop_region, input.box.height,
                                              *input.frame_part, input.hand_centre, input.hand_prior);
    reading.hand_located = true;
    reading.hand_from_pose = hand.centred_on_given;
    reading.hand_prior_moved = hand.prior_moved;
    reading.hand_region = hand.region;
    reading.hand_confidence = hand.location.confidence;
    reading.locate_ms = millisecondsSince(start);
    start = std::chrono::steady_clock::now();
    reading.scores = stage.classify(hand);
    reading.classify_ms = millisecondsSince(start);
    return reading;
  }
  static const GestureModelFiles& checked(const GestureModelFiles& files) {
    if (files.second_model.empty()) {
      throw Error("hand stage: the hand locator " + files.crop_model + " needs its hand classifier (hand_classifier_model)");
    }
    return files;
  }
  GestureModelFiles files_;
  // mutable: the stage's nets run forward passes (cv::dnn::Net::forward is not const).
  mutable HandStage stage_;
  mutable std::optional<HandStage> quick_;
};

}  // namespace
}  // namespace urgr

URGR_REGISTER_GESTURE_MODEL("hand_heatmap", [](const urgr::GestureModelFiles& files) -> std::unique_ptr<urgr::GestureModel> {
  return std::make_unique<urgr::HandStageModel>(files);
})
