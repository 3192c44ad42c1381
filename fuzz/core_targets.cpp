#include "core_targets.hpp"

#include <unistd.h>

#include <array>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <memory>
#include <numeric>
#include <vector>

#include <opencv2/core.hpp>

#include "fuzz_input.hpp"
#include "urgr/perception/annotate.hpp"
#include "urgr/behavior/behavior.hpp"
#include "urgr/behavior/behavior_input.hpp"
#include "urgr/behavior/behavior_config.hpp"
#include "urgr/perception/crop.hpp"
#include "urgr/common/error.hpp"
#include "urgr/perception/gesture_classifier.hpp"
#include "urgr/models/model_sidecar.hpp"
#include "urgr/perception/person_detector.hpp"
#include "urgr/perception/hand_landmarks.hpp"
#include "urgr/perception/pose_estimator.hpp"
#include "urgr/perception/recognizer.hpp"
#include "urgr/behavior/robot_adapter.hpp"
#include "urgr/perception/super_resolver.hpp"

namespace urgr_fuzz {
namespace {

namespace fs = std::filesystem;

void require(bool condition, const std::string& what) {
  if (!condition) throw InvariantViolation(what);
}

urgr::BodyVelocity commandedVelocity(const urgr::RobotCommand& command) {
  if (const auto* go1 = std::get_if<urgr::Go1Command>(&command)) return {go1->vx, go1->vy, go1->yaw_speed};
  return std::get<urgr::BodyVelocity>(command);
}

// The state machine asks only for what a validated config allows, so the robot adapter (which clamps
// to the robot's ranges) never has to change a velocity: a change means the behaviour exceeded a limit.
void requireInsideTheRobotsRanges(const urgr::MotionIntent& intent, urgr::RobotAdapter& adapter) {
  require(std::isfinite(intent.velocity.vx) && std::isfinite(intent.velocity.vy) &&
              std::isfinite(intent.velocity.yaw_rate) && std::isfinite(intent.pitch_rad),
          "a non-finite intent");
  const urgr::BodyVelocity v = commandedVelocity(adapter.command(intent));
  if (!intent.walk || intent.posture != urgr::PostureIntent::Stand) return;
  require(v.vx == intent.velocity.vx && v.vy == intent.velocity.vy && v.yaw_rate == intent.velocity.yaw_rate,
          "state machine output outside the ranges of the robot adapter '" + adapter.name() + "'");
}

std::string rectText(const cv::Rect2f& r) {
  return "[" + std::to_string(r.x) + ", " + std::to_string(r.y) + ", " + std::to_string(r.width) + ", " +
         std::to_string(r.height) + "]";
}

// A scratch folder for sidecars written beside a model, removed when the process ends.
class ScratchDir {
 public:
  ScratchDir() {
    std::string pattern = (fs::temp_directory_path() / "urgr-fuzz-XXXXXX").string();
    if (::mkdtemp(pattern.data()) == nullptr) throw std::runtime_error("cannot create a scratch folder");
    path_ = pattern;
  }
  ~ScratchDir() {
    std::error_code ignored;
    fs::remove_all(path_, ignored);
  }
  const fs::path& path() const { return path_; }

 private:
  fs::path path_;
};

const fs::path& scratch() {
  static ScratchDir dir;
  return dir.path();
}

// Writes `sidecar_text` as the sidecar of a link to `model`, so the loader reads the fuzzed document
// with a real graph; returns the ONNX path to load.
std::string modelWithSidecar(const std::string& model, const std::string& sidecar_text) {
  const fs::path onnx = scratch() / "model.onnx";
  if (!fs::is_symlink(onnx) || fs::read_symlink(onnx) != model) {
    fs::remove(onnx);
    fs::create_symlink(model, onnx);
  }
  std::ofstream(scratch() / "model.json", std::ios::binary | std::ios::trunc) << sidecar_text;
  return onnx.string();
}

cv::Mat testPattern(int width, int height) {
  cv::Mat image(height, width, CV_8UC3);
  cv::randu(image, cv::Scalar::all(0), cv::Scalar::all(256));
  return image;
}

void checkScores(const urgr::GestureScores& scores, const std::string& where) {
  float sum = 0;
  for (float p : scores.probabilities) {
    require(std::isfinite(p) && p >= 0.0f && p <= 1.0001f, where + ": probability out of [0, 1]");
    sum += p;
  }
  require(std::fabs(sum - 1.0f) < 1e-3f, where + ": probabilities sum to " + std::to_string(sum));
  require(scores.confidence >= 0.0f && scores.confidence <= 1.0001f, where + ": confidence out of [0, 1]");
}

}  // namespace

// ---------------------------------------------------------------- model sidecar JSON
void fuzzSidecar(const std::uint8_t* data, std::size_t size, const ModelDirs& dirs) {
  const std::string text(reinterpret_cast<const char*>(data), size);
  urgr::ModelSidecar sidecar;
  try {
    sidecar = urgr::ModelSidecar::parse(text, "fuzz.json");
  } catch (const urgr::Error&) {
    return;
  }
  const auto& input = sidecar.input;
  require(input.width > 0 && input.height > 0 && input.channels == 3, "parsed sidecar has a bad input size");
  require(input.scale > 0 && std::isfinite(input.scale), "parsed sidecar has a bad scale");
  for (double s : input.std) require(s != 0.0, "parsed sidecar has a zero std");

  // The blob must have the declared shape (skipped for inputs too large to allocate in a fuzz loop).
  if (static_cast<long long>(input.width) * input.height <= (1 << 20)) {
    const cv::Mat blob = sidecar.makeBlob(testPattern(7, 5));
    require(blob.dims == 4 && blob.size[0] == 1 && blob.size[1] == 3 && blob.size[2] == input.height &&
                blob.size[3] == input.width,
            "makeBlob shape differs from the sidecar's input");
  }

  // The model-specific readers of the same document, each with a real graph beside it.
  const cv::Mat crop = testPattern(40, 56);
  try {
    if (sidecar.output_kind == "image") {
      urgr::SuperResolver hqnet(modelWithSidecar(dirs.test_models + "/hqnet.onnx", text));
      const cv::Mat restored = hqnet.enhance(crop);
      require(restored.type() == CV_8UC3 && !restored.empty(), "HQ-Net output is not a BGR image");
    } else if (sidecar.output_kind == "class_logits" || sidecar.output_kind == "class_probabilities") {
      urgr::GestureClassifier classifier(modelWithSidecar(dirs.test_models + "/gvit.onnx", text));
      checkScores(classifier.classify(crop), "classifier");
    } else if (sidecar.output_kind == "nanodet_gfl") {
      urgr::PersonDetector detector(modelWithSidecar(dirs.shipped_models + "/person_detector.onnx", text), {});
      for (const auto& person : detector.detect(crop)) {
        require(person.box.x >= 0 && person.box.y >= 0 && person.box.br().x <= crop.cols + 1e-3f &&
                    person.box.br().y <= crop.rows + 1e-3f,
                "detection " + rectText(person.box) + " outside the frame");
      }
    }
  } catch (const urgr::Error&) {
  }
}

// ---------------------------------------------------------------- behaviour YAML
void fuzzBehaviorYaml(const std::uint8_t* data, std::size_t size) {
  const std::string text(reinterpret_cast<const char*>(data), size);
  urgr::BehaviorConfig config;
  try {
    config = urgr::parseBehaviorConfig(text, "fuzz.yaml");
  } catch (const urgr::Error&) {
    return;
  }
  // What the parser accepts must pass validation on its own and drive the state machine safely:
  // every gesture held stably, then silence, must give commands inside the robot's ranges and a stop.
  urgr::validateBehaviorConfig(config, "fuzz.yaml (revalidated)");
  const std::unique_ptr<urgr::RobotAdapter> adapter = urgr::makeRobotAdapter(config, "fuzz.yaml");
  double now = 100.0;
  urgr::BehaviorStateMachine machine(config, now);
  std::string message;
  machine.setEnabled(true, now, message);
  const double period = 1.0 / config.rate_hz;
  // Beckoning first, while the robot stands: after thumbs-down it would lie down, and the stand-up
  // (seconds) outlasts the frames below, so the approach would never start and go unchecked.
  std::vector<urgr::Gesture> order = {urgr::Gesture::Beckoning};
  for (urgr::Gesture gesture : urgr::kAllGestures) {
    if (gesture != urgr::Gesture::Beckoning) order.push_back(gesture);
  }
  for (urgr::Gesture gesture : order) {
    // One user long enough for the gesture to become stable and act, then someone else on the last frame
    // (identities that changed on every frame would never let a gesture act: no motion to check).
    const int frames = config.recognition.agreement_n + 4;
    for (int frame = 0; frame < frames; ++frame) {
      urgr::GestureObservation seen;
      seen.gesture = gesture;
      seen.confidence = 1.0;
      seen.arm = frame % 2 ? "left" : "";
      seen.distance_m = 10.0;
      seen.bearing_rad = 0.2;
      seen.user_id = frame == 0 ? urgr::kNoUser : frame + 1 < frames ? 1 : 2;
      seen.distance_is_upper_bound = frame % 4 == 3;           // now and then the user's box is cut
      machine.observe(seen, now);
      const urgr::MotionIntent intent = machine.update(now);
      // A range that is only an upper bound never walks the robot forward (it may be inside the standoff).
      require(!(seen.distance_is_upper_bound && intent.velocity.vx > 0), "walked forward on an upper-bound range");
      requireInsideTheRobotsRanges(intent, *adapter);
      now += period;
    }
  }
  now += config.gesture_timeout_s + period;
  require(!machine.update(now).moves(), "velocity after the gesture timeout");
}

// ---------------------------------------------------------------- behaviour messages
// A stream of GestureStamped as a sender might write them (any field, any value), through the same
// check and state machine as behavior_node. Invariants: no velocity while faulted; no forward walk or
// turn unless the last message that showed the user gave a finite, plausible range and bearing within
// the gesture timeout; every command inside the Go1 ranges; silence stops everything.
void fuzzBehaviorMessages(const std::uint8_t* data, std::size_t size) {
  FuzzInput in(data, size);
  urgr::BehaviorConfig config = urgr::defaultBehaviorConfig();
  config.start_enabled = true;
  const std::unique_ptr<urgr::RobotAdapter> adapter = urgr::makeRobotAdapter(config, "fuzz defaults");
  double now = 100.0;
  urgr::BehaviorStateMachine machine(config, now);
  const double frame = 1.0 / 30.0;
  const auto anyDouble = [&in](double plausible_low, double plausible_high) {
    switch (in.takeInRange(0, 3)) {
      case 0: return in.take<double>();  // any bit pattern: NaN, inf, 1e300, denormals
      case 1: return std::numeric_limits<double>::quiet_NaN();
      default:
        return plausible_low + (plausible_high - plausible_low) * static_cast<double>(in.takeInRange(0, 1000)) / 1000.0;
    }
  };
  static const char* kNames[] = {"none", "pointing", "thumbs_down", "thumbs_up", "stop", "beckoning", "BECKONING", "", "wave"};
  static const char* kArms[] = {"", "left", "right", "LEFT", "up"};
  double last_usable = -1e9;  // when the last accepted message showing the user had a usable position
  while (in.remaining() > 0) {
    urgr::GestureMessage m;
    m.gesture = static_cast<int>(in.takeInRange(0, 7));
    m.gesture_name = in.takeBool() ? std::string(urgr::gestureName(*urgr::gestureFromId(std::min(m.gesture, 5))))
                                   : kNames[in.takeInRange(0, 8)];
    m.confidence = anyDouble(0.7, 1.0);
    const int count = static_cast<int>(in.takeInRange(0, 7));
    for (int i = 0; i < count; ++i) m.probabilities.push_back(anyDouble(0.0, 1.0));
    m.user_found = in.takeBool() || in.takeBool();
    m.user_id = static_cast<int>(in.takeInRange(-1, 2));
    m.arm = kArms[in.takeInRange(0, 4)];
    m.distance_m = anyDouble(0.5, 30.0);
    m.distance_is_upper_bound = in.takeInRange(0, 7) == 0;
    m.bearing_rad = anyDouble(-0.6, 0.6);
    const int repeats = static_cast<int>(in.takeInRange(1, 12));  // a message held for some frames
    for (int r = 0; r < repeats; ++r) {
      const urgr::GestureMessageCheck checked = urgr::checkGestureMessage(m, config);
      if (checked.ok()) {
        machine.observe(*checked.observation, now);
        const auto& o = *checked.observation;
        const bool shows_user = o.user_id != urgr::kNoUser || std::isfinite(o.distance_m) || std::isfinite(o.bearing_rad);
        if (urgr::userPositionUsable(o.distance_m, o.bearing_rad, config.user)) {
          last_usable = now;
        } else if (shows_user) {
          last_usable = -1e9;
        }
      } else {
        machine.setFault(checked.describe(), now);
      }
      const urgr::MotionIntent intent = machine.update(now);
      const bool faulted = machine.stateName() == "fault";
      require(!(faulted && intent.moves()), "velocity while faulted: " + machine.lastCause());
      const bool walks_or_turns = intent.velocity.vx != 0.0 || intent.velocity.yaw_rate != 0.0;
      require(!walks_or_turns || now - last_usable < config.gesture_timeout_s,
              "walked or turned without a finite, plausible range and bearing (state " + machine.stateName() + ")");
      requireInsideTheRobotsRanges(intent, *adapter);
      now += frame;
    }
    if (in.takeInRange(0, 15) == 0) {  // now and then the operator enables motion again
      std::string message;
      machine.setEnabled(true, now, message);
    }
  }
  now += config.gesture_timeout_s + frame;
  require(!machine.update(now).moves(), "velocity after the gesture timeout");
}

// ---------------------------------------------------------------- crop rule
void fuzzCrop(const std::uint8_t* data, std::size_t size) {
  FuzzInput in(data, size);
  const cv::Rect2f box(in.take<float>(), in.take<float>(), in.take<float>(), in.take<float>());
  const cv::Size frame_size(static_cast<int>(in.takeInRange(0, 65535)), static_cast<int>(in.takeInRange(0, 65535)));
  // Half the inputs use a plausible ratio, the other half any double bit pattern.
  const double a = in.takeBool() ? in.take<double>() : static_cast<double>(in.takeInRange(1, 4000)) / 100.0;
  const cv::Size output_size(static_cast<int>(in.takeInRange(-2, 300)), static_cast<int>(in.takeInRange(-2, 300)));

  cv::Rect region;
  try {
    region = urgr::cropRegion(box, frame_size, a);
  } catch (const urgr::Error&) {
    return;
  }
  const std::string where = "cropRegion(" + rectText(box) + ", " + std::to_string(frame_size.width) + "x" +
                            std::to_string(frame_size.height) + ", a=" + std::to_string(a) + ")";
  require(region.width >= 0 && region.height >= 0, where + ": negative size");
  if (!region.empty()) {
    require(region.x >= 0 && region.y >= 0 && region.x + region.width <= frame_size.width &&
                region.y + region.height <= frame_size.height,
            where + ": region outside the frame");
    // The margin only grows the box: whatever of the box lies in the frame lies in the region.
    const double bx0 = std::clamp<double>(box.x, 0, frame_size.width);
    const double by0 = std::clamp<double>(box.y, 0, frame_size.height);
    const double bx1 = std::clamp<double>(static_cast<double>(box.x) + box.width, 0, frame_size.width);
    const double by1 = std::clamp<double>(static_cast<double>(box.y) + box.height, 0, frame_size.height);
    if (bx1 > bx0 && by1 > by0) {
      require(region.x <= bx0 && region.y <= by0 && region.x + region.width >= bx1 && region.y + region.height >= by1,
              where + ": region does not contain the box");
    }
  }
  // cropUser on frames up to a megapixel: the edges matter here, not the size (nor the content).
  const long long pixels = static_cast<long long>(frame_size.width) * frame_size.height;  // Size::area() is int
  if (pixels == 0 || pixels > (1 << 20)) return;
  const cv::Mat frame(frame_size, CV_8UC3, cv::Scalar(10, 20, 30));
  try {
    const cv::Mat crop = urgr::cropUser(frame, box, output_size, a);
    require(crop.size() == output_size && crop.type() == CV_8UC3, where + ": crop has the wrong size or type");
  } catch (const urgr::Error&) {
    require(region.empty() || output_size.width <= 0 || output_size.height <= 0,
            where + ": cropUser refused a non-empty region");
  }
}

// ---------------------------------------------------------------- recognizer
namespace {

// Pipelines the fuzzer picks from: each stage on and off, the test nets and the shipped detector.
urgr::RecognizerConfig pipeline(int index, const ModelDirs& dirs) {
  urgr::RecognizerConfig config;
  const std::string test = dirs.test_models + "/", shipped = dirs.shipped_models + "/";
  switch (index) {
    case 0: break;  // no models: the whole frame is the user
    case 1: config.hqnet_model = test + "hqnet.onnx"; config.classifier_model = test + "gvit.onnx"; break;
    case 2: config.classifier_model = test + "gvit.onnx"; config.crop_ratio = 0.5; break;
    case 3: config.hqnet_model = test + "hqnet.onnx"; config.min_image_size = 1; break;
    case 4:
      config.detector_model = shipped + "person_detector.onnx";
      config.hqnet_model = test + "hqnet.onnx";
      config.classifier_model = test + "gvit.onnx";
      config.detector.score_threshold = 0.05f;  // many boxes, also poor ones at the frame edges
      break;
    case 5:  // the shipped detector at its own threshold, straight into the classifier
      config.detector_model = shipped + "person_detector.onnx";
      config.classifier_model = test + "gvit.onnx";
      break;
    case 6:  // the shipped recognizer: detector, pose, hand stage with the pose prior and its quick read,
             // searched every 3rd frame with the user followed by the pose between searches (state
             // across inputs)
      config.detector_model = shipped + "person_detector.onnx";
      config.pose_model = shipped + "pose_estimator.onnx";
      config.hand_locator_model = shipped + "hand_locator.onnx";
      config.hand_classifier_model = shipped + "hand_classifier.onnx";
      config.hand_quick_locator_model = shipped + "single_locator/hand_locator.onnx";
      config.hand_quick_classifier_model = shipped + "single_locator/hand_classifier.onnx";
      config.hand_quick_min_confidence = 0.9;
      config.detector.score_threshold = 0.05f;
      config.search.detect_every = 3;
      config.search.follow_pose = true;
      break;
    default:  // the whole frame as the user, read by the shipped body-pose and hand-landmark nets
      config.pose_model = shipped + "pose_estimator.onnx";
      config.hand_landmarks_model = shipped + "hand_landmarks.onnx";
      config.hand_landmarks_min_forearm_px = 2;  // any forearm: the landmarks run on most poses
      break;
  }
  return config;
}
constexpr int kPipelines = 8;

urgr::Recognizer& recognizerFor(int index, const ModelDirs& dirs) {
  static std::array<std::unique_ptr<urgr::Recognizer>, kPipelines> cache;
  auto& slot = cache[static_cast<std::size_t>(index)];
  // A model that does not load is a broken fuzz set-up, not a finding: let the exception say which.
  if (!slot) slot = std::make_unique<urgr::Recognizer>(pipeline(index, dirs));
  return *slot;
}

}  // namespace

void fuzzRecognizer(const std::uint8_t* data, std::size_t size, const ModelDirs& dirs) {
  FuzzInput in(data, size);
  const int index = static_cast<int>(in.takeInRange(0, kPipelines - 1));
  const int width = static_cast<int>(in.takeInRange(0, 1024));
  const int height = static_cast<int>(in.takeInRange(0, 1024));
  constexpr std::array<int, 7> depths = {CV_8U, CV_8S, CV_16U, CV_16S, CV_32S, CV_32F, CV_64F};
  // Most frames are 8UC3 (what gets past the type check); the rest any depth and 1..4 channels.
  const bool bgr = in.takeBool();
  const int depth = bgr ? CV_8U : depths[static_cast<std::size_t>(in.takeInRange(0, depths.size() - 1))];
  const int channels = bgr ? 3 : static_cast<int>(in.takeInRange(1, 4));
  const bool as_view = in.takeBool();  // a non-continuous view into a larger buffer
  urgr::CameraIntrinsics camera;
  const int camera_kind = static_cast<int>(in.takeInRange(0, 2));
  if (camera_kind == 1) {
    camera = urgr::CameraIntrinsics::fromFieldOfView(std::max(width, 1), std::max(height, 1), 1.1);
  } else if (camera_kind == 2) {  // whatever a camera_info may carry
    camera.fx = in.take<double>();
    camera.fy = in.take<double>();
    camera.cx = in.take<double>();
    camera.cy = in.take<double>();
    camera.width = in.take<std::int32_t>();
    camera.height = in.take<std::int32_t>();
  }
  // The pose pipeline also reads the pose of any box (NaN, inf, huge, outside the frame) directly.
  const cv::Rect2f pose_box(in.take<float>(), in.take<float>(), in.take<float>(), in.take<float>());
  // ... and the hand landmarks of any square: centre, side, up (NaN, inf, zero, huge).
  const cv::Point2f hand_centre(in.take<float>(), in.take<float>());
  const float hand_side = in.take<float>();
  const cv::Point2f hand_up(in.take<float>(), in.take<float>());
  const std::string pixels = in.takeRest();

  const int type = CV_MAKETYPE(depth, channels);
  const int pad = as_view ? 3 : 0;
  cv::Mat buffer(height + pad, width + 2 * pad, type, cv::Scalar::all(0));
  if (!pixels.empty()) {
    // The pixel bytes, repeated to fill the frame.
    for (int row = 0; row < buffer.rows; ++row) {
      std::uint8_t* p = buffer.ptr<std::uint8_t>(row);
      const std::size_t row_bytes = buffer.cols * buffer.elemSize();
      for (std::size_t i = 0; i < row_bytes; ++i) {
        p[i] = static_cast<std::uint8_t>(pixels[(row * row_bytes + i) % pixels.size()]);
      }
    }
  }
  const cv::Mat frame = as_view ? buffer(cv::Rect(pad, pad, width, height)) : buffer;

  urgr::Recognizer& recognizer = recognizerFor(index, dirs);
  urgr::Recognition result;
  try {
    result = recognizer.recognize(frame, camera_kind == 0 ? nullptr : &camera);
  } catch (const urgr::Error&) {
    return;
  }
  require(type == CV_8UC3, "a non-8UC3 frame was accepted");
  require(result.user >= -1 && result.user < static_cast<int>(result.persons.size()), "user index out of range");
  for (const auto& person : result.persons) {
    const cv::Rect2f& b = person.box;
    require(std::isfinite(b.x) && std::isfinite(b.y) && b.width > 0 && b.height > 0 && b.x >= 0 && b.y >= 0 &&
                b.br().x <= width + 1e-3f && b.br().y <= height + 1e-3f,
            "person box " + rectText(b) + " outside the " + std::to_string(width) + "x" + std::to_string(height) +
                " frame");
  }
  if (result.classified) checkScores(result.scores, "recognizer");
  if (!result.crop_region.empty()) {
    require((result.crop_region & cv::Rect(0, 0, width, height)) == result.crop_region, "crop region outside the frame");
  }
  if (!result.pose.empty()) {
    require(result.pose.keypoints.size() == 17, "pose of " + std::to_string(result.pose.keypoints.size()) + " keypoints");
    for (const auto& k : result.pose.keypoints) {
      require(std::isfinite(k.point.x) && std::isfinite(k.point.y) && k.score >= 0 && k.score <= 1,
              "pose keypoint " + k.name + " not finite or its score not in [0, 1]");
    }
  }
  if (!result.hand_landmarks.empty()) {
    require(result.hand_landmarks.points.size() == 21, "hand landmarks of " +
                                                           std::to_string(result.hand_landmarks.points.size()) + " points");
    for (const auto& k : result.hand_landmarks.points) {
      require(std::isfinite(k.point.x) && std::isfinite(k.point.y), "hand landmark " + k.name + " not finite");
    }
  }
  if (index == kPipelines - 1) {
    static urgr::HandLandmarker landmarker(dirs.shipped_models + "/hand_landmarks.onnx");
    const urgr::HandLandmarks hand = landmarker.estimate(frame, hand_centre, hand_side, hand_up);
    require(hand.empty() || hand.points.size() == 21, "hand landmarks of a fuzzed square: not 21 points");
    static urgr::PoseEstimator estimator(dirs.shipped_models + "/pose_estimator.onnx");
    const urgr::Pose pose = estimator.estimate(frame, pose_box);  // an 8UC3 frame: only an empty pose may come
    for (const auto& k : pose.keypoints) {
      require(std::isfinite(k.point.x) && std::isfinite(k.point.y), "pose of box " + rectText(pose_box) + " not finite");
    }
  }
  // The annotated image the node publishes while someone watches.
  cv::Mat annotated = frame.clone();
  urgr::drawRecognition(annotated, result, 12.5);
}

}  // namespace urgr_fuzz
