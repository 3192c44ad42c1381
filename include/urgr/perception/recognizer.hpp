// The whole per-frame pipeline of the paper: person detector -> crop rule -> HQ-Net (when the user is
// far) -> the gesture model (gesture_model.hpp: GViT on the crop, or the hand stage: hand locator on
// the crop -> hand crop of the frame -> hand classifier); beside them the body-pose net on the user
// (pose_estimator.hpp). The ROS node, the nodelet, urgr_image, urgr_eval and urgr_bench all run this
// one class.
#pragma once

#include <array>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include <opencv2/core.hpp>

#include "urgr/perception/camera_model.hpp"
#include "urgr/common/gesture.hpp"
#include "urgr/perception/gesture_classifier.hpp"
#include "urgr/perception/gesture_model.hpp"
#include "urgr/perception/hand_landmarks.hpp"
#include "urgr/perception/hand_stage.hpp"
#include "urgr/perception/person_detector.hpp"
#include "urgr/perception/person_finder.hpp"
#include "urgr/perception/pose_estimator.hpp"
#include "urgr/perception/scene_cut.hpp"
#include "urgr/perception/user_follower.hpp"
#include "urgr/perception/super_resolver.hpp"

namespace urgr {

/// When the person search runs: it costs 1-2.3 detector passes of 60-80 ms, the nets after
/// it ~7 ms, so searching less often than every frame lets every camera frame get a gesture.
struct PersonSearchSchedule {
  // The search runs on every Nth frame only (1 = every frame); on the frames between, the user's box
  // is the last search's (deterministic: evaluation, tests). A search that did not see the user is
  // followed by another on the next frame.
  int detect_every = 1;
  // Between searches move the boxes by their tracks' constant-velocity estimate. Off: on the demo
  // clip the estimate is mostly arm-motion jitter and scene cuts, and held boxes matched the labels
  // more often (81.2 % vs 79.5 % at detect_every 3; asynchronous user recall 0.62 vs 0.43: docs/EXPERIMENTS.md).
  bool predict_motion = false;
  // Between searches the user's box follows the body pose (user_follower.hpp): the last search's box
  // carried to where the user's head, torso and legs are on the frame before; when the pose loses them
  // there (after it had them on the search's frame), the next frame is searched. Needs a pose model
  // (without one it does nothing); predict_motion still moves the other people.
  bool follow_pose = true;
  // PipelinedRecognizer only: the search runs on its own thread on the newest frame (older ones are
  // dropped, never queued); every frame is located with the newest completed search, predicted
  // forward (and followed by the pose). With detect_every N > 1, while the newest search has the user,
  // a frame is offered to the search only when N frames have passed since the last one offered (the
  // search then leaves CPU to the nets); without a user every frame is.
  bool asynchronous = false;
  // Asynchronous: a frame whose newest completed search is older than this (seconds from that
  // search's frame to this frame), or failed, has no user: a stale box never keeps a gesture alive.
  double max_age_s = 0.5;
  // Asynchronous: the search thread's nice value above the process's (0..19), so that the frame's own
  // path runs first when both want a core (the search's boxes are followed by the pose meanwhile).
  int search_nice = 0;
  // A frame unlike the one before (scene_cut.hpp: mean absolute difference of grey thumbnails above
  // this many grey levels; 0 = never) is a scene cut: the people tracked are forgotten (whoever is
  // found next has a new identity) and the frame is searched at once, before it is read (asynchronous:
  // no earlier search is used again, and the frames until the cut frame's search ends have no user;
  // PipelinedRecognizer). Without it a clip's cut held the last scene's box for up to a search period,
  // and with the zoomed tiles off while tracked a far user of the new scene stayed unfound until the
  // old track expired.
  double scene_cut_threshold = 8.0;

  /// Throws urgr::Error naming the first invalid field.
  void validate() const;
};

struct RecognizerConfig {
  // Each stage's ONNX file (its JSON sidecar beside it). An empty path switches the stage off:
  // no detector = the whole frame is the user (pre-cropped input); no HQ-Net = never enhance;
  // no classifier = gesture NONE with confidence 0. A non-empty path that cannot be loaded throws.
  std::string detector_model;
  std::string hqnet_model;
  std::string classifier_model;
  // The hand stage (hand_stage.hpp), the other gesture classifier: both files or neither, and not
  // together with classifier_model.
  std::string hand_locator_model;
  std::string hand_classifier_model;
  MirrorRead hand_mirror_read = MirrorRead::kAsModel;  // how the locator is read (hand_stage.hpp)
  // The hand stage's quick read (both files or neither; needs the hand stage): a cheaper locator +
  // classifier pair, read without its mirror image, runs first, and its answer stands when its top
  // probability is at least hand_quick_min_confidence, in (0, 1]; otherwise the full pair above reads
  // the frame too. The models' manifest names the shipped pair and its threshold (chosen on val).
  std::string hand_quick_locator_model;
  std::string hand_quick_classifier_model;
  double hand_quick_min_confidence = 0;
  // The body-pose net (pose_estimator.hpp) on the user: keypoints for urgr/skeleton, the gesturing
  // arm (GestureStamped.arm) and, with hand_from_pose, where the hand stage reads the hand.
  std::string pose_model;
  // The hand stage's crop centred on the pose's hand (past the gesturing arm's wrist) when the pose
  // shows one, instead of the locator's peak; the locator still runs (its features feed the classifier).
  bool hand_from_pose = false;
  // The pose's hands (each arm whose elbow and wrist it sees) as a prior on the hand locator's heat map
  // (pose_reading.hpp handPriorFromPose): a cell near one gains up to hand_pose_prior_gain logits, times
  // the keypoints' score (and hand_pose_prior_idle_weight for a hanging arm), falling off with a
  // standard deviation of hand_pose_prior_sigma x the box height. Gain 0 switches it off;
  // hand_from_pose, where it applies, takes precedence.
  double hand_pose_prior_gain = 8;
  double hand_pose_prior_sigma = 0.1;
  double hand_pose_prior_idle_weight = 0.25;
  // The 21 hand landmarks (hand_landmarks.hpp) on the gesturing arm's hand, where the pose shows its
  // forearm at least hand_landmarks_min_forearm_px long (a ~32 px hand: nearer than ~3 m on a 640x480
  // webcam); the crop is a square of hand_landmarks_side_over_forearm x the forearm around the pose's
  // hand, turned so that the forearm points up.
  std::string hand_landmarks_model;
  double hand_landmarks_min_forearm_px = 40;
  double hand_landmarks_side_over_forearm = 1.6;

  PersonDetectorOptions detector;
  PersonFinderOptions finder;          // small-person search, identities and the user policy
  PersonSearchSchedule search;         // on which frames the person search runs
  double hqnet_max_diagonal_px = 230;  // HQ-Net runs when the user box diagonal is below this
  double crop_ratio = 0;               // the crop rule's a; 0 = the classifier sidecar's (6.5 if none)
  double person_height_m = 1.7;        // height prior for the range estimate
  int min_image_size = 16;             // smaller frames are rejected: no person fits in them
  // Larger frames are rejected before anything is copied or resized: one 8000x6000 frame costs
  // ~600 MB in conversions and buffers, on a robot computer that may not have it.
  int max_image_width = 3840;
  int max_image_height = 2160;

  /// Empty when a width x height frame may be processed, else why not (too small or too large).
  std::string checkFrameSize(int width, int height) const;

  /// Throws urgr::Error naming the first invalid field.
  void validate() const;
};

struct StageMilliseconds {
  // crop: the crop rule (with the hand stage also the copy of the frame part the hand crop reads);
  // locate_hand: the hand locator and the hand crop rule; classify: GViT, or the hand classifier.
  // user_guess: user_policy gesturing's gesture guess on the people of this frame's search (part of
  // the search: of detect, or of the asynchronous search's own time); 0 when it did not run.
  // pose: the body-pose net on the user (0 when it did not run; part of locate(), not of the nets'
  // stage: see Located); hand_landmarks likewise, the hand-landmark net.
  double detect = 0, crop = 0, enhance = 0, locate_hand = 0, classify = 0, total = 0, user_guess = 0, pose = 0,
         hand_landmarks = 0;
};

struct Recognition {
  std::vector<PersonDetection> persons;  // every person found, best first
  int user = -1;                         // index into persons of the user; -1 when nobody was found
  bool user_found() const { return user >= 0; }
  int user_id = -1;                      // the user's identity across frames; -1 when none (it outlives
                                         // short misses: see seenUserId())
  /// The identity of the user seen on this frame, -1 when none is (a message's or a report's user_id).
  int seenUserId() const { return user_found() ? user_id : -1; }
  int people_seen = 0;                   // distinct people since start or reset()
  std::vector<cv::Rect> search_regions;  // where the detector looked on this frame (none between searches)
  int search_age_frames = 0;             // 0: the person search ran on this frame; n: the boxes are those
                                         // of the search n frames earlier, predicted to this frame
  double search_age_ms = 0;              // asynchronous search: from that search's frame to this one
  bool search_stale = false;             // asynchronous search: no usable search (none yet, older than
                                         // max_age_s, failed, other frame size): no user on this frame
  bool scene_cut = false;                // unlike the frame before (search.scene_cut_threshold): the people
                                         // tracked were forgotten and this frame searched
  int people_guessed = 0;                // user_policy gesturing: people its guess read on this frame's search

  bool classified = false;               // a classifier ran on the user's crop (or hand crop)
  GestureScores scores;                  // meaningful when classified
  bool enhanced = false;                 // HQ-Net restored the crop
  cv::Rect crop_region;                  // the crop fed to the nets, in frame pixels
  bool hand_located = false;             // the hand stage ran: the two fields below are meaningful
  cv::Rect hand_region;                  // the hand crop, frame pixels (may reach past the frame's edge)
  float hand_confidence = 0;             // the hand locator's peak probability (diagnostic)
  bool hand_from_pose = false;           // hand_region is centred on the pose's hand, not the locator's peak
  bool hand_prior_moved = false;         // the pose prior moved the hand from the locator's own peak
  QuickRead hand_quick_read = QuickRead::kNone;  // whether the hand stage's quick read answered alone
  bool user_followed = false;            // the user's box was carried from the last search by the pose
  Pose pose;                             // the user's keypoints in frame pixels; empty without a pose net or user
  std::string arm;                       // the gesturing arm from the pose: "left", "right" (the user's own) or ""
  HandLandmarks hand_landmarks;          // that arm's hand, 21 landmarks; empty when not read (no model,
                                         // no gesturing arm, or its hand too small)
  UserPosition position{};               // NaN fields when the camera or the user is unknown
  StageMilliseconds ms;
};

class Recognizer {
 public:
  /// Loads every configured model. Throws urgr::Error naming the first file that fails.
  explicit Recognizer(const RecognizerConfig& config);
  /// The person detector given as a function (test doubles) instead of config.detector_model, which
  /// must be empty; the small-person search runs it as it runs the real one.
  Recognizer(const RecognizerConfig& config, PersonFinder::DetectFn detector);
  ~Recognizer();

  /// One BGR 8-bit frame. `camera` may be null or invalid (then range and bearing are NaN).
  /// Throws urgr::Error for an empty, too small or non-8UC3 frame; the pipeline state is unchanged.
  Recognition recognize(const cv::Mat& bgr, const CameraIntrinsics* camera = nullptr);

  /// recognize() in its two stages, for PipelinedRecognizer. locate() is the stateful part (person
  /// search and identities, range estimate, the crop) and must see the frames in order;
  /// enhanceAndClassify() runs HQ-Net and the classifier on that crop and shares no state with
  /// locate(), so the nets of frame t may run on another thread while frame t+1 is located.
  struct Located {
    Recognition result;  // everything but the nets' output; ms.detect, ms.crop filled
    cv::Mat crop;        // the user's crop at the first net's input size; empty when no net runs
    bool enhance = false;
    // A gesture model that reads the full-resolution frame beyond the person crop (the hand stage):
    // a copy of the part it can read, since the caller may reuse the frame's buffer before
    // enhanceAndClassify() runs.
    FramePart hand_frame_part;
    // The gesturing arm's hand from the pose (frame pixels), for hand_from_pose.
    std::optional<cv::Point2f> pose_hand;
    // The pose's hands as a prior on the hand stage's heat map (hand_pose_prior_gain).
    HandPrior hand_prior;
  };
  /// Throws urgr::Error as recognize(). With search.detect_every N > 1 the search runs on every Nth
  /// frame (the first, and whenever the frame size changes) and the frames between get its boxes
  /// predicted forward (predictFound).
  Located locate(const cv::Mat& bgr, const CameraIntrinsics* camera = nullptr);
  /// locate() in its two parts, for the asynchronous search (PipelinedRecognizer). search() is the
  /// person search alone (the stateful part: call it from one thread, frames in order;
  /// `frames_since_last_search` as PersonFinder::find); without a detector the whole frame is the user.
  FoundPeople search(const cv::Mat& bgr, int frames_since_last_search = 1);
  /// The rest of locate() on people found by search() (or predicted from it): the frame checks, range
  /// estimate, crop and the body pose (with a pose net; it reads `bgr` itself, and keeps the pipelined
  /// recognizer's two threads about equally busy); ms.detect 0. Shares no state with search() (call it
  /// from one thread: the pose net is one cv::dnn::Net). Throws urgr::Error as recognize().
  /// `follower`: the one that gave people's user box (people.user_followed); the box it fits to this
  /// frame's own pose replaces that box before the crop, so a moved arm is not cropped a frame late.
  Located locateFound(const cv::Mat& bgr, const CameraIntrinsics* camera, const FoundPeople& people,
                      const UserFollower* follower = nullptr) const;
  /// Throws urgr::Error when a net fails.
  Recognition enhanceAndClassify(Located located);

  /// Forgets tracked people, the user and the last search: for unrelated images (a dataset) or after a
  /// camera jump.
  void reset();
  /// Forgets the people tracked, the user and the last search, but keeps giving out new identities
  /// (a scene cut: whoever is found next is not the user of before). Not while a search() runs.
  void forgetPeople();

  /// Human-readable lines on which stages are off and why, for start-up logs and the demo.
  std::vector<std::string> describeStages() const;

  const RecognizerConfig& config() const { return config_; }
  double cropRatio() const { return crop_ratio_; }

 private:
  RecognizerConfig config_;
  double crop_ratio_ = 6.5;
  std::unique_ptr<PersonDetector> detector_;
  std::unique_ptr<PersonFinder> finder_;  // runs detector_ over the regions of each frame
  std::unique_ptr<SuperResolver> hqnet_;
  // The gesture model (gesture_model.hpp), made from its crop model's sidecar kind: the
  // person-crop classifier (classifier_model) or the hand stage (hand_locator_model + hand_classifier_model).
  std::unique_ptr<GestureModel> gesture_;
  std::unique_ptr<PoseEstimator> pose_;
  std::unique_ptr<HandLandmarker> hand_landmarker_;
  // user_policy gesturing: a second copy of the gesture net for choosing the user. The search runs on
  // another thread than the nets in the pipelined and asynchronous modes, and one cv::dnn::Net must
  // not run on two threads at once.
  std::unique_ptr<PoseEstimator> user_guess_pose_;
  std::unique_ptr<GestureGuess> user_guess_model_;
  /// user_policy gesturing: loads the guess and installs it in the finder. With a pose model, each
  /// person's pose read as gesturing (an arm raised from the body: gesturingProbability); without one,
  /// 1 - P(NONE) of the gesture net on each person's crop.
  void installGestureGuess();
  std::vector<double> guessGesturing(const cv::Mat& bgr, const std::vector<PersonDetection>& people);
  // search.detect_every > 1: the newest search and the frames located since.
  std::optional<FoundPeople> last_search_;
  int frames_since_search_ = 0;
  UserFollower follower_;  // search.follow_pose: the user's box between searches
  bool search_next_ = false;  // the follower lost the user: the next frame is searched
  SceneCutDetector scene_cut_;  // locate(): frames in a row (the asynchronous search has its own)
};

}  // namespace urgr
