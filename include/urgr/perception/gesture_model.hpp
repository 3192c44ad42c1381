// The gesture model seam: whatever reads the user's gesture from the person crop (and the pose, and
// the frame around the crop when it needs it). The recognizer runs one GestureModel, made from the
// sidecar "output.kind" of the model file that reads the person crop: the person-crop classifier
// (GViT and its baselines, kind class_logits) and the hand stage (hand locator kind hand_heatmap +
// hand classifier) are the two built in. Adding a model is one file in src/core/perception/gesture_models/ that
// registers a factory with URGR_REGISTER_GESTURE_MODEL, and a sidecar naming its kind.
#pragma once

#include <functional>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include <opencv2/core.hpp>

#include "urgr/perception/gesture_classifier.hpp"
#include "urgr/perception/hand_stage.hpp"
#include "urgr/perception/pose_estimator.hpp"

namespace urgr {

/// The files a gesture model is made from (RecognizerConfig's names).
struct GestureModelFiles {
  std::string crop_model;    // reads the person crop: classifier_model, or hand_locator_model
  std::string second_model;  // a second net where the kind has one (hand_classifier_model), else ""
  MirrorRead mirror_read = MirrorRead::kAsModel;  // the hand stage's locator read
  // The hand stage's quick read: a cheaper locator + classifier pair (read without its mirror image)
  // runs first; its answer stands when its top probability is at least quick_min_confidence, else
  // the full pair reads the frame. Empty: every frame is read by the full pair.
  std::string quick_crop_model, quick_second_model;
  double quick_min_confidence = 0;
};

/// Who read a frame's gesture when the model has a quick read (GestureModelFiles::quick_*).
enum class QuickRead {
  kNone,      // the model has no quick read (or did not run)
  kAnswered,  // the quick read was confident enough: its answer stands
  kPassedOn,  // it was not: the full model read the frame
};
const char* quickReadName(QuickRead read);  // "none", "answered", "passed_on"

/// One frame's user, as a gesture model reads it.
struct GestureInput {
  cv::Mat person_crop;         // the crop rule's crop at personCropSize() (HQ-Net-restored where it ran)
  cv::Rect crop_region;        // that crop in frame pixels
  cv::Rect2f box;              // the user's box, frame pixels
  const FramePart* frame_part = nullptr;  // keepFramePart()'s copy (empty when the model keeps none)
  const Pose* pose = nullptr;             // the user's pose; empty without a pose net
  std::optional<cv::Point2f> hand_centre;  // where to read the hand (the pose's, with hand_from_pose)
  HandPrior hand_prior;                     // the pose's hands as a prior where the model places a hand
};

/// What a gesture model read.
struct GestureReading {
  GestureScores scores;
  bool hand_located = false;   // the model placed a hand crop: the three fields below are meaningful
  cv::Rect hand_region;        // frame pixels (may reach past the frame's edge)
  float hand_confidence = 0;
  bool hand_from_pose = false;  // hand_region was centred on GestureInput::hand_centre
  bool hand_prior_moved = false;  // GestureInput::hand_prior moved the hand from where the model alone put it
  QuickRead quick_read = QuickRead::kNone;
  double locate_ms = 0;         // placing the hand (0 for a model that reads the crop alone)
  double classify_ms = 0;
};

/// user_policy gesturing without a pose net: how likely a person is gesturing, read by the model on
/// their plain person crop (its own copy of the nets: it runs on the person search's thread).
class GestureGuess {
 public:
  virtual ~GestureGuess() = default;
  virtual double gesturing(const cv::Mat& bgr, const cv::Rect2f& box, double crop_ratio) = 0;
};

class GestureModel {
 public:
  virtual ~GestureModel() = default;

  /// The person crop's size (the first net's input).
  virtual cv::Size personCropSize() const = 0;
  /// The crop rule's a the model was trained with (its sidecar's crop.a), when it says.
  virtual std::optional<double> cropRatio() const = 0;
  /// True when the model was trained on HQ-Net-restored crops (it refuses to run without HQ-Net).
  virtual bool trainedBehindHqNet() const { return false; }
  /// Whether hand_centre is read (the hand stage: hand_from_pose is allowed).
  virtual bool readsHandCentre() const { return false; }

  /// On the frame's thread: a copy of the part of `frame` the model reads beyond the person crop
  /// (the caller may reuse the frame's buffer before read() runs). Empty by default.
  virtual FramePart keepFramePart(const cv::Mat& frame, const cv::Rect& crop_region, double box_height) const;

  /// Reads the gesture. Throws urgr::Error when a net fails.
  virtual GestureReading read(const GestureInput& input) = 0;

  /// A second copy for user_policy gesturing's guess.
  virtual std::unique_ptr<GestureGuess> makeGuess() const = 0;

  /// One line for start-up logs: the files and how the model reads.
  virtual std::string describe() const = 0;
};

/// Makes a gesture model from its files; throws urgr::Error naming the file that fails.
using GestureModelFactory = std::function<std::unique_ptr<GestureModel>(const GestureModelFiles&)>;

/// Registers `factory` for crop models whose sidecar "output.kind" is `kind`. Returns true, so that a
/// model file can register at static initialisation (URGR_REGISTER_GESTURE_MODEL). Throws
/// urgr::Error when `kind` is empty or already registered.
bool registerGestureModel(const std::string& kind, GestureModelFactory factory);

/// The registered kinds, sorted.
std::vector<std::string> gestureModelKinds();

/// The gesture model for files.crop_model, by its sidecar's output.kind. Throws urgr::Error naming
/// the file, its kind and the known kinds when none is registered for it, or as the factory does.
std::unique_ptr<GestureModel> makeGestureModel(const GestureModelFiles& files);

}  // namespace urgr

#define URGR_GESTURE_MODEL_CONCAT_(a, b) a##b
#define URGR_GESTURE_MODEL_NAME_(line) URGR_GESTURE_MODEL_CONCAT_(urgr_gesture_model_registered_, line)
/// Registers the GestureModelFactory that follows `kind` under `kind` at static initialisation; use at
/// namespace scope in the model's own file.
#define URGR_REGISTER_GESTURE_MODEL(kind, ...)                                                                   \
  namespace {                                                                                                   \
  [[maybe_unused]] const bool URGR_GESTURE_MODEL_NAME_(__LINE__) = ::urgr::registerGestureModel(kind, __VA_ARGS__); \
  }
