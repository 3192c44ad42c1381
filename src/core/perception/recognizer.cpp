#include "urgr/perception/recognizer.hpp"

#include "urgr/perception/pose_reading.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <sstream>

#include "urgr/perception/crop.hpp"
#include "urgr/common/error.hpp"
#include "urgr/common/stopwatch.hpp"

namespace urgr {
namespace {


void requireRange(const char* name, double value, double low, double high) {
  if (!(value >= low && value <= high)) {
    std::ostringstream msg;
    msg << "recognizer parameter " << name << " must be in [" << low << ", " << high << "], got " << value;
    throw Error(msg.str());
  }
}

// The model that reads the person crop, for messages.
std::string cropModelName(const RecognizerConfig& config) {
  return config.classifier_model.empty() ? "hand locator " + config.hand_locator_model
                                         : "gesture classifier " + config.classifier_model;
}

}  // namespace

void PersonSearchSchedule::validate() const {
  requireRange("detect_every", detect_every, 1, 1000);
  requireRange("max_search_age_s", max_age_s, 0.001, 60.0);
  requireRange("scene_cut_threshold", scene_cut_threshold, 0.0, 255.0);
  requireRange("async_search_nice", search_nice, 0, 19);
}

void RecognizerConfig::validate() const {
  requireRange("detector score_threshold", detector.score_threshold, 0.0, 1.0);
  requireRange("detector nms_threshold", detector.nms_threshold, 0.0, 1.0);
  requireRange("detector threads", detector.threads, 0, 64);
  requireRange("hqnet_max_diagonal_px", hqnet_max_diagonal_px, 0.0, 1e5);
  if (crop_ratio != 0) requireRange("crop_ratio", crop_ratio, 0.5, 100.0);
  requireRange("person_height_m", person_height_m, 0.3, 3.0);
  requireRange("hand_landmarks_min_forearm_px", hand_landmarks_min_forearm_px, 2.0, 4096.0);
  requireRange("hand_landmarks_side_over_forearm", hand_landmarks_side_over_forearm, 0.5, 10.0);
  requireRange("hand_pose_prior_gain", hand_pose_prior_gain, 0.0, 50.0);
  requireRange("hand_pose_prior_sigma", hand_pose_prior_sigma, 0.01, 2.0);
  requireRange("hand_pose_prior_idle_weight", hand_pose_prior_idle_weight, 0.0, 1.0);
  requireRange("min_image_size", min_image_size, 1, 4096);
  requireRange("max_image_width", max_image_width, std::max(min_image_size, 64), 16384);
  requireRange("max_image_height", max_image_height, std::max(min_image_size, 64), 16384);
  if (hand_locator_model.empty() != hand_classifier_model.empty()) {
    throw Error("recognizer: the hand stage needs both hand_locator_model and hand_classifier_model, got only " +
                (hand_locator_model.empty() ? "hand_classifier_model \"" + hand_classifier_model + "\""
                                            : "hand_locator_model \"" + hand_locator_model + "\""));
  }
  if (hand_quick_locator_model.empty() != hand_quick_classifier_model.empty()) {
    throw Error("recognizer: the hand stage's quick read needs both hand_quick_locator_model and "
                "hand_quick_classifier_model, got only \"" +
                (hand_quick_locator_model.empty() ? hand_quick_classifier_model : hand_quick_locator_model) + "\"");
  }
  if (!hand_quick_locator_model.empty()) {
    if (hand_locator_model.empty()) {
      throw Error("recognizer: the quick read \"" + hand_quick_locator_model + "\" reads ahead of the hand stage, " +
                  "and no hand stage is configured (hand_locator_model + hand_classifier_model)");
    }
    if (!(hand_quick_min_confidence > 0 && hand_quick_min_confidence <= 1)) {
      throw Error("recognizer: hand_quick_min_confidence must be in (0, 1], got " +
                  std::to_string(hand_quick_min_confidence));
    }
  }
  if (!classifier_model.empty() && !hand_locator_model.empty()) {
    throw Error("recognizer: classifier_model \"" + classifier_model + "\" and the hand stage (hand_locator_model \"" +
                hand_locator_model + "\") are two gesture classifiers: choose one classifier");
  }
  finder.validate();
  search.validate();
}

Recognizer::Recognizer(const RecognizerConfig& config) : config_(config) {
  config_.validate();
  scene_cut_ = SceneCutDetector(config_.search.scene_cut_threshold);
  if (!config_.detector_model.empty()) {
    detector_ = std::make_unique<PersonDetector>(config_.detector_model, config_.detector);
    finder_ = std::make_unique<PersonFinder>(*detector_, config_.finder);
  }
  if (!config_.hqnet_model.empty()) hqnet_ = std::make_unique<SuperResolver>(config_.hqnet_model);
  if (!config_.classifier_model.empty() || !config_.hand_locator_model.empty()) {
    GestureModelFiles files;
    files.crop_model = config_.classifier_model.empty() ? config_.hand_locator_model : config_.classifier_model;
    files.second_model = config_.hand_classifier_model;
    files.mirror_read = config_.hand_mirror_read;
    files.quick_crop_model = config_.hand_quick_locator_model;
    files.quick_second_model = config_.hand_quick_classifier_model;
    files.quick_min_confidence = config_.hand_quick_min_confidence;
    gesture_ = makeGestureModel(files);
  }
  if (!config_.pose_model.empty()) pose_ = std::make_unique<PoseEstimator>(config_.pose_model);
  if (!config_.hand_landmarks_model.empty()) {
    if (!pose_) {
      throw Error("recognizer: hand_landmarks_model reads the hand the body pose shows and needs a pose model "
                  "(pose_model)");
    }
    hand_landmarker_ = std::make_unique<HandLandmarker>(config_.hand_landmarks_model);
  }
  if (config_.hand_from_pose && !(pose_ && gesture_ && gesture_->readsHandCentre())) {
    throw Error("recognizer: hand_from_pose places the hand stage's crop from the pose and needs both a pose model "
                "(pose_model) and the hand stage (hand_locator_model + hand_classifier_model)");
  }
  const std::string crop_model_name = cropModelName(config_);
  if (hqnet_ && gesture_) {
    // The restored crop goes straight into the next net: at another size it would be resized a second
    // time, which neither net was trained on. A model pair that does not fit is refused at start-up.
    const cv::Size next = gesture_->personCropSize();
    if (next != hqnet_->inputSize()) {
      std::ostringstream what;
      what << "recognizer: HQ-Net " << config_.hqnet_model << " restores " << hqnet_->inputSize().width << "x"
           << hqnet_->inputSize().height << " crops but the " << crop_model_name << " takes " << next.width << "x"
           << next.height << ": they were not trained together (switch HQ-Net off "
           << "with hqnet_model \"none\", or use a matching pair)";
      throw Error(what.str());
    }
  }
  if (gesture_ && gesture_->trainedBehindHqNet() && !hqnet_) {
    // Unrestored crops are inputs that model never saw in training: refuse rather than guess.
    throw Error("recognizer: the " + crop_model_name + " was trained on HQ-Net-restored crops "
                "(its sidecar's training.sr_front) but no HQ-Net is configured: set hqnet_model to the HQ-Net it was "
                "trained behind, or use a locator trained without one");
  }
  if (config_.finder.policy == UserPolicy::Gesturing && !pose_) {
    if (!gesture_) {
      throw Error("recognizer: user_policy gesturing chooses the person who gestures and needs a body-pose model "
                  "(pose_model) or a gesture classifier (classifier_model or the hand stage); none is configured");
    }
    if (gesture_->trainedBehindHqNet()) {
      throw Error("recognizer: user_policy gesturing reads unrestored person crops, but the " + crop_model_name +
                  " was trained behind HQ-Net: use highest_score or largest_box");
    }
  }
  if (config_.crop_ratio > 0) {
    crop_ratio_ = config_.crop_ratio;
  } else if (gesture_ && gesture_->cropRatio()) {
    crop_ratio_ = *gesture_->cropRatio();
  } else {
    crop_ratio_ = kDefaultCropRatio;
  }
  if (finder_) installGestureGuess();
}

void Recognizer::installGestureGuess() {
  if (config_.finder.policy != UserPolicy::Gesturing) return;
  // Loaded only here, once there is a person search to choose in (no detector: nobody to choose).
  // The pose first: learned from real people, it reads a raised arm on anyone, where the gesture nets
  // (trained on renders only) read their own figure's hand.
  if (pose_) {
    user_guess_pose_ = std::make_unique<PoseEstimator>(config_.pose_model);
  } else {
    user_guess_model_ = gesture_->makeGuess();
  }
  finder_->setGestureGuess([this](const cv::Mat& bgr, const std::vector<PersonDetection>& people) {
    return guessGesturing(bgr, people);
  });
}

std::vector<double> Recognizer::guessGesturing(const cv::Mat& bgr, const std::vector<PersonDetection>& people) {
  std::vector<double> gesturing;
  for (const PersonDetection& person : people) {
    gesturing.push_back(user_guess_pose_ ? gesturingProbability(user_guess_pose_->estimate(bgr, person.box))
                                         : user_guess_model_->gesturing(bgr, person.box, crop_ratio_));
  }
  return gesturing;
}

Recognizer::Recognizer(const RecognizerConfig& config, PersonFinder::DetectFn detector) : Recognizer(config) {
  if (!config_.detector_model.empty()) {
    throw Error("recognizer: a detector function and detector_model \"" + config_.detector_model + "\" are two detectors");
  }
  finder_ = std::make_unique<PersonFinder>(std::move(detector), config_.finder);
  installGestureGuess();
}

Recognizer::~Recognizer() = default;

void Recognizer::reset() {
  forgetPeople();
  if (finder_) finder_->reset();
  scene_cut_.reset();
}

void Recognizer::forgetPeople() {
  if (finder_) finder_->forgetPeople();
  last_search_.reset();
  frames_since_search_ = 0;
  follower_.reset();
  search_next_ = false;
}

std::vector<std::string> Recognizer::describeStages() const {
  std::vector<std::string> lines;
  lines.push_back(detector_ ? "person detector: " + config_.detector_model +
                                (config_.finder.small_person_search ? " (small-person search: tiles + tracked window)"
                                                                    : " (one full-frame pass)")
                            : "person detector: OFF (no model configured): the whole frame is taken as the user");
  if (finder_) {
    const PersonFinderOptions& finder = config_.finder;
    if (finder.policy == UserPolicy::Gesturing) {
      std::ostringstream line;
      line << "user choice (several people): the one most likely gesturing by the "
           << (user_guess_pose_ ? "pose (an arm raised from the body)"
               : !config_.hand_locator_model.empty() ? "hand locator's person-crop guess"
                                                     : "gesture classifier")
           << " (of up to "
           << finder.gesture_candidates << " read; the highest detector score when nobody is above 0.5); a tracked "
           << "user below 0.5 hands over to someone at " << finder.gesture_handover << " or more";
      lines.push_back(line.str());
    } else {
      lines.push_back(std::string("user choice (nobody tracked): ") +
                      (finder.policy == UserPolicy::LargestBox ? "the largest box" : "the highest detector score"));
    }
  }
  const PersonSearchSchedule& schedule = config_.search;
  const std::string between = schedule.predict_motion ? "moved by their tracks' velocity" : "held where they were found";
  if (schedule.asynchronous) {
    std::ostringstream line;
    line << "person search: asynchronous, on its own thread on the newest frame; every frame gets the newest search's "
            "boxes (" << between << "); no user when that search is older than " << schedule.max_age_s << " s";
    lines.push_back(line.str());
  } else if (schedule.detect_every > 1) {
    lines.push_back("person search: every " + std::to_string(schedule.detect_every) +
                    " frames; the frames between get the last search's boxes (" + between + ")");
  }
  if (!hqnet_) {
    lines.push_back("HQ-Net: OFF (no model configured): crops are classified unrestored");
  } else if (!gesture_) {
    lines.push_back("HQ-Net: " + config_.hqnet_model + " loaded but not run: no gesture classifier would see its output");
  } else {
    lines.push_back("HQ-Net: " + config_.hqnet_model + " (user box diagonal < " +
                    std::to_string(static_cast<int>(config_.hqnet_max_diagonal_px)) + " px)" +
                    (!config_.hand_locator_model.empty() && !gesture_->trainedBehindHqNet()
                         ? "; the hand locator was trained on unrestored crops, not behind it"
                         : ""));
  }
  if (gesture_) {
    lines.push_back("gesture classifier: " + gesture_->describe());
  } else {
    lines.push_back("gesture classifier: OFF (no model configured): every gesture reads NONE, confidence 0");
  }
  lines.push_back(pose_ ? "body pose: " + config_.pose_model + " (" + std::to_string(pose_->keypointNames().size()) +
                              " keypoints on the user's crop: urgr/skeleton, the gesturing arm" +
                              (config_.hand_from_pose ? ", the hand stage's crop centre)"
                               : config_.hand_pose_prior_gain > 0 && gesture_ && gesture_->readsHandCentre()
                                   ? ", a prior on where the hand stage finds the hand)"
                                   : ")")
                        : "body pose: OFF (no model configured): no skeleton, the gesturing arm unknown");
  if (hand_landmarker_) {
    std::ostringstream line;
    line << "hand landmarks: " << config_.hand_landmarks_model << " (21 points on the gesturing hand where its forearm "
         << "is at least " << config_.hand_landmarks_min_forearm_px << " px long: urgr/hand_landmarks)";
    lines.push_back(line.str());
  }
  std::ostringstream crop;
  crop << "crop rule: box + diag/" << crop_ratio_ << " on every side";
  lines.push_back(crop.str());
  return lines;
}

Recognition Recognizer::recognize(const cv::Mat& bgr, const CameraIntrinsics* camera) {
  return enhanceAndClassify(locate(bgr, camera));
}

std::string RecognizerConfig::checkFrameSize(int width, int height) const {
  const std::string size = std::to_string(width) + "x" + std::to_string(height);
  if (width < min_image_size || height < min_image_size) {
    return "frame of " + size + " is smaller than min_image_size " + std::to_string(min_image_size);
  }
  if (width > max_image_width || height > max_image_height) {
    return "frame of " + size + " is larger than max_image_width x max_image_height " +
           std::to_string(max_image_width) + "x" + std::to_string(max_image_height);
  }
  return std::string();
}

namespace {

void checkFrame(const cv::Mat& bgr, const RecognizerConfig& config) {
  if (bgr.empty()) throw Error("empty frame");
  if (bgr.type() != CV_8UC3) throw Error("frame must be 8-bit 3-channel BGR");
  const std::string size_problem = config.checkFrameSize(bgr.cols, bgr.rows);
  if (!size_problem.empty()) throw Error(size_problem);
}

}  // namespace

Recognizer::Located Recognizer::locate(const cv::Mat& bgr, const CameraIntrinsics* camera) {
  checkFrame(bgr, config_);
  const auto stage = std::chrono::steady_clock::now();
  const bool cut = scene_cut_.isCut(bgr);
  if (cut) forgetPeople();  // then searched below: nobody is tracked
  const int every = config_.search.detect_every;
  FoundPeople people;
  const bool follow = config_.search.follow_pose && pose_ != nullptr;
  // Between searches only while the last one saw the user: a frame without one is searched again at
  // once (nobody to read meanwhile), as the asynchronous search does.
  if (last_search_ && last_search_->user >= 0 && frames_since_search_ + 1 < every &&
      last_search_->frame == bgr.size() && !search_next_) {
    people = predictFound(*last_search_, ++frames_since_search_, config_.search.predict_motion);
    if (follow) followUser(follower_, people);
  } else {
    people = search(bgr, last_search_ ? frames_since_search_ + 1 : 1);
    if (every > 1) last_search_ = people;
    frames_since_search_ = 0;
    search_next_ = false;
  }
  const double detect_ms = millisecondsSince(stage);
  Located located = locateFound(bgr, camera, people, follow ? &follower_ : nullptr);
  located.result.scene_cut = cut;
  located.result.ms.detect = detect_ms;
  located.result.ms.total += detect_ms;
  const Recognition& seen = located.result;
  if (follow && seen.user_found()) {
    if (people.frames_since_search == 0) {
      follower_.anchor(seen.user_id, seen.persons[static_cast<std::size_t>(seen.user)].box, seen.pose);
    } else if (follower_.anchored() && !follower_.advance(seen.user_id, seen.pose)) {
      // The pose no longer finds the user in the box (they moved off it, or something came between):
      // search the next frame rather than crop the held box until the schedule's next search.
      search_next_ = true;
    }
  }
  return located;
}

FoundPeople Recognizer::search(const cv::Mat& bgr, int frames_since_last_search) {
  if (finder_) return finder_->find(bgr, frames_since_last_search);
  FoundPeople whole_frame;
  // One view, one user: the same identity on every frame.
  whole_frame.persons.push_back({0, cv::Rect2f(0, 0, static_cast<float>(bgr.cols), static_cast<float>(bgr.rows)), 1.0f, 0, {0, 0}});
  whole_frame.user = 0;
  whole_frame.user_id = 0;
  whole_frame.people_seen = 1;
  whole_frame.frame = bgr.size();
  return whole_frame;
}

Recognizer::Located Recognizer::locateFound(const cv::Mat& bgr, const CameraIntrinsics* camera,
                                            const FoundPeople& people, const UserFollower* follower) const {
  checkFrame(bgr, config_);
  Located located;
  Recognition& result = located.result;
  for (const TrackedPerson& person : people.persons) result.persons.push_back({person.box, person.score});
  result.user = people.user;
  result.user_id = people.user_id;
  result.people_seen = people.people_seen;
  result.search_regions = people.regions;
  result.search_age_frames = people.frames_since_search;
  result.user_followed = people.user_followed;
  if (people.frames_since_search == 0) {
    result.people_guessed = people.people_guessed;
    result.ms.user_guess = people.guess_ms;
  }

  if (result.user_found()) {
    cv::Rect2f& box = result.persons[static_cast<std::size_t>(result.user)].box;
    if (pose_) {
      // Here, on the frame's own thread, rather than beside the gesture nets on the pipelined
      // recognizer's second thread: locate() hands this pose to the user follower before the next
      // frame is located (which box that frame gets, or whether it is searched). With the hand quick
      // read this thread is the slower of the two (~38 against ~17 ms a frame, docs/BENCHMARKS.md).
      const auto stage = std::chrono::steady_clock::now();
      result.pose = pose_->estimate(bgr, box);
      const auto arm = gesturingArm(result.pose);
      if (arm) {
        result.arm = arm->side;
        located.pose_hand = arm->hand;
      }
      if (config_.hand_pose_prior_gain > 0) {
        located.hand_prior = handPriorFromPose(result.pose, config_.hand_pose_prior_gain, config_.hand_pose_prior_sigma,
                                               config_.hand_pose_prior_idle_weight);
      }
      if (people.user_followed && follower != nullptr) {
        // Between searches the box came from the poses of earlier frames; this frame's own pose
        // carries it again, so an arm that moved since (a gesture's start or end) is in the crop now
        // rather than a frame late. The pose itself stays the one read on the earlier box's crop.
        const cv::Rect2f whole(0, 0, static_cast<float>(bgr.cols), static_cast<float>(bgr.rows));
        const auto refit = follower->follow(result.user_id, result.pose);
        if (refit && (*refit & whole).area() > 0) box = *refit & whole;
      }
      result.ms.pose = millisecondsSince(stage);
      const cv::Point2f forearm = arm ? arm->wrist - arm->elbow : cv::Point2f();
      const double forearm_px = std::hypot(forearm.x, forearm.y);
      if (hand_landmarker_ && arm && forearm_px >= config_.hand_landmarks_min_forearm_px) {
        const auto landmarks = std::chrono::steady_clock::now();
        result.hand_landmarks = hand_landmarker_->estimate(
            bgr, arm->hand, static_cast<float>(config_.hand_landmarks_side_over_forearm * forearm_px), forearm);
        result.ms.hand_landmarks = millisecondsSince(landmarks);
      }
    }
    if (camera != nullptr && camera->valid()) {
      const CameraIntrinsics frame_camera =
          camera->width == bgr.cols && camera->height == bgr.rows ? *camera : camera->scaledTo(bgr.cols, bgr.rows);
      result.position = estimateUserPosition(box, frame_camera, config_.person_height_m);
    } else {
      result.position = estimateUserPosition(box, CameraIntrinsics{}, config_.person_height_m);
    }

    if (hqnet_ || gesture_) {
      // Crop straight to the size of the first net that will see it: one resize, as in training.
      // Restoring a crop that no net classifies would be CPU spent for nothing.
      located.enhance = hqnet_ && gesture_ && std::hypot(box.width, box.height) < config_.hqnet_max_diagonal_px;
      const auto stage = std::chrono::steady_clock::now();
      result.crop_region = cropRegion(box, bgr.size(), crop_ratio_);
      const cv::Size crop_size = located.enhance || !gesture_ ? hqnet_->inputSize() : gesture_->personCropSize();
      located.crop = cropUser(bgr, box, crop_size, crop_ratio_);
      if (gesture_) located.hand_frame_part = gesture_->keepFramePart(bgr, result.crop_region, box.height);
      result.ms.crop = millisecondsSince(stage);
    }
  }
  result.ms.total = result.ms.crop + result.ms.pose + result.ms.hand_landmarks;
  return located;
}

Recognition Recognizer::enhanceAndClassify(Located located) {
  Recognition& result = located.result;
  if (located.crop.empty()) return std::move(result);
  cv::Mat crop = std::move(located.crop);
  if (located.enhance) {
    const auto stage = std::chrono::steady_clock::now();
    crop = hqnet_->enhance(crop);
    result.enhanced = true;
    result.ms.enhance = millisecondsSince(stage);
  }
  if (gesture_) {
    GestureInput input;
    input.person_crop = crop;
    input.crop_region = result.crop_region;
    input.box = result.persons[static_cast<std::size_t>(result.user)].box;
    input.frame_part = &located.hand_frame_part;
    input.pose = &result.pose;
    if (config_.hand_from_pose) input.hand_centre = located.pose_hand;
    input.hand_prior = std::move(located.hand_prior);
    const GestureReading reading = gesture_->read(input);
    result.scores = reading.scores;
    result.classified = true;
    result.hand_located = reading.hand_located;
    result.hand_from_pose = reading.hand_from_pose;
    result.hand_prior_moved = reading.hand_prior_moved;
    result.hand_quick_read = reading.quick_read;
    result.hand_region = reading.hand_region;
    result.hand_confidence = reading.hand_confidence;
    result.ms.locate_hand = reading.locate_ms;
    result.ms.classify = reading.classify_ms;
  }
  result.ms.total += result.ms.enhance + result.ms.locate_hand + result.ms.classify;
  return std::move(result);
}

}  // namespace urgr
