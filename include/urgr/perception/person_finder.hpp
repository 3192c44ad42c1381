// Finding and keeping the user at up to ~28 m: a 1.75 m person at 25 m is ~40 px tall in a 640x480
// frame and ~35 px after the stretch to the 416 net input, where one full-frame pass often misses
// them. PersonFinder runs the detector on several regions per frame:
//   - a full-frame pass (every frame while nobody is the user, every Nth frame once the user is tracked),
//   - overlapping zoomed tiles, a few per frame in round-robin order (the whole frame every few frames),
//   - a zoomed window around the user's predicted box, every frame while the user is tracked, at a
//     smaller net input (the user fills a fixed share of the window, so few net pixels suffice),
// merges the boxes, keeps identities across frames (IoU / centre distance to a constant-velocity
// prediction) and chooses the user: the tracked user first, else by policy (highest score, largest
// box, or the person a caller-given gesture guess reads as gesturing). A bystander gets their own
// identity and does not take over while the user's track lives; under the gesturing policy they do
// when the user reads as not gesturing and they read as gesturing.
#pragma once

#include <algorithm>

#include <functional>
#include <string>
#include <vector>

#include <opencv2/core.hpp>

#include "urgr/perception/person_detector.hpp"

namespace urgr {

// Gesturing: the person a gesture guess reads as most likely making a gesture (PersonFinder::
// setGestureGuess; the Recognizer installs one), else the highest score; and a tracked user who reads
// NONE hands over to someone else read as gesturing. A near bystander scores higher than a far user,
// so highest_score hands the robot to whoever stands closest (models/README.md 'The user among
// several people').
enum class UserPolicy { HighestScore, LargestBox, Gesturing };

/// "highest_score", "largest_box" or "gesturing"; throws urgr::Error naming the value otherwise.
UserPolicy userPolicyFromName(const std::string& name);

/// Intersection over union of two boxes (0 when both are empty).
double boxIou(const cv::Rect2f& a, const cv::Rect2f& b);
const char* userPolicyName(UserPolicy policy);

struct PersonFinderOptions {
  bool small_person_search = true;  // false: one full-frame pass per frame (the plain detector)
  int full_frame_every = 4;         // while the user is tracked, the full-frame pass runs every Nth search
                                    // (every Nth frame when every frame is searched; so do the tiles' turns)
  int tile_rows = 3;                // zoomed tile grid over the frame (tiles keep the frame's aspect)
  int tile_cols = 3;
  double tile_overlap = 0.25;       // fraction of a tile shared with its neighbour (> a far person's size)
  int tiles_per_frame = 2;          // tiles scanned per frame while no user is tracked
  int tiles_per_frame_tracked = 1;  // ... and while the user is tracked (far newcomers; 0 = none: a third
                                    // less CPU, same user recall, fewer bystanders found: docs/EXPERIMENTS.md)
  double window_scale = 5.0;        // tracked window height = this x the user's box height (a 3x window
                                    // upsamples a far person so much that the net misses them)
  int min_window_height = 160;      // px; the tracked window never zooms in further than this
  int window_input_size = 0;        // detector input side for the tracked window (0 = the detector's own).
                                    // The window is window_scale user heights tall, so the user is input/5
                                    // px tall in the net at any distance; 320 costs ~60 % of 416 but found
                                    // the demo user at 20 m in fewer frames (docs/EXPERIMENTS.md)
  float window_score_threshold = 0.25f;  // the window accepts weaker boxes: the user is known to be there
  double merge_iou = 0.5;           // boxes of overlapping passes above this IoU are one person
  double match_iou = 0.2;           // a box continues a track above this IoU with the track's prediction,
  double match_centre = 0.75;       // or with its centre within this x the track's height of it
  int max_missed = 8;               // frames a track survives unseen where it was searched for (frames, not
                                    // searches: a search after unsearched frames counts them all); a track
                                    // always outlives its first missed search, which may come a whole
                                    // search interval after the last sighting
  UserPolicy policy = UserPolicy::HighestScore;  // who becomes the user when nobody is tracked (gesturing:
                                                 // also who takes over from a tracked user)
  int gesture_candidates = 3;       // gesturing: at most this many people are read on a search with several
                                    // (best score first; the tracked user and the best others): one guess each
  double gesture_handover = 0.8;    // gesturing: a tracked user read as not gesturing (< 0.5) hands over to
                                    // another person read as gesturing with at least this probability
                                    // (0.5-1; the behaviour filter's confidence is 0.8 too)
  float user_start_score = 0.0f;    // a person becomes the user only once one of their boxes scored at least
                                    // this (0 = any kept box). Kept boxes down to the detector's threshold
                                    // still track them and keep a user: the detector invents people in
                                    // real scenes mostly at low scores (docs/EXPERIMENTS.md, section 5)
  double user_min_height_ratio = 0.0;  // ... and only with a box at least this many times as tall as wide
                                    // (0 = any shape): a standing person's box is ~2.4x as tall as wide, and
                                    // a third of the detector's false boxes on real photos are wider than
                                    // tall (docs/EXPERIMENTS.md, section 5)

  /// Throws urgr::Error naming the first invalid field and its value.
  void validate() const;
};

/// The score a box needs in a search region with its own threshold (`region_threshold`, 0 = none: the
/// tracked window's weaker one, since someone is known to be there), given the detector's: the
/// region's, never stricter than the detector's, whatever the two are set to.
inline float regionScoreThreshold(float region_threshold, float detector_threshold) {
  return region_threshold > 0 ? std::min(region_threshold, detector_threshold) : detector_threshold;
}

struct TrackedPerson {
  int id = -1;          // stable identity, 0, 1, 2, ... in order of first sighting
  cv::Rect2f box;       // this frame's box, frame pixels
  float score = 0;
  int frames_seen = 0;  // frames this identity has been detected in
  cv::Point2f velocity; // the track's centre motion per frame (constant-velocity prediction)
};

struct FoundPeople {
  std::vector<TrackedPerson> persons;  // people detected in this frame, best score first
  int user = -1;                       // index into persons of the user; -1 when the user is not seen now
  int user_id = -1;                    // the user's identity (kept through short misses); -1 when none
  int people_seen = 0;                 // distinct identities since construction or reset()
  int passes = 0;                      // detector passes run on this frame
  std::vector<cv::Rect> regions;       // the regions searched on this frame (for overlays and tests)
  cv::Size frame;                      // size of the frame searched
  int frames_since_search = 0;         // 0: searched on this frame; n: predictFound() n frames on
  bool user_followed = false;          // the user's box is the pose follower's, not the search's
  // user_policy gesturing: how many people the gesture guess read on this search, and its wall time
  // (part of the search's; 0 and 0 when it did not run)
  int people_guessed = 0;
  double guess_ms = 0;
};

/// The people of `searched` (a find() result) on the frame `frames_ahead` frames later, without a
/// detector pass: every box moved by its track's velocity times `frames_ahead` (`follow_motion`
/// false: left where it was found); no regions, no passes, and the gesture guess's record only at
/// frames_ahead 0 (the search's own frame). A person whose box would leave the frame
/// is dropped (the user too: then there is no user, `user_id` stays).
FoundPeople predictFound(const FoundPeople& searched, int frames_ahead, bool follow_motion);

class PersonFinder {
 public:
  /// Boxes in frame pixels of the people inside `region` of `bgr` scoring at least `score_threshold`
  /// (0: the detector's own threshold), as PersonDetector::detectIn.
  using DetectFn = std::function<std::vector<PersonDetection>(const cv::Mat& bgr, const cv::Rect& region,
                                                              float score_threshold)>;
  /// Same, at a net input side of `input_size` (0: the detector's own).
  using SizedDetectFn = std::function<std::vector<PersonDetection>(const cv::Mat& bgr, const cv::Rect& region,
                                                                   float score_threshold, int input_size)>;

  /// Runs `detector`, which must outlive the finder (and prepares its window input size). Throws
  /// urgr::Error on invalid options, e.g. a window_input_size the detector's sidecar does not allow.
  PersonFinder(PersonDetector& detector, const PersonFinderOptions& options);
  /// A detector that ignores input sizes (test doubles).
  PersonFinder(DetectFn detect, const PersonFinderOptions& options);
  PersonFinder(SizedDetectFn detect, const PersonFinderOptions& options);

  /// One frame of a sequence (BGR 8-bit). `frames_since_last_find` > 1 when the frames between were
  /// not searched (detect_every, the asynchronous search): the tracks' predictions step that far.
  /// Throws urgr::Error on an empty or non-8UC3 frame, or a step below 1.
  FoundPeople find(const cv::Mat& bgr, int frames_since_last_find = 1);

  /// For UserPolicy::Gesturing: the probability that each of `people` is making a gesture (1 - P(NONE)
  /// of a gesture guess on their crop), one value per person in order. Called from the thread that calls
  /// find(), on searches that found more than one person, with at most gesture_candidates of them.
  using GestureGuess = std::function<std::vector<double>(const cv::Mat& bgr, const std::vector<PersonDetection>& people)>;
  void setGestureGuess(GestureGuess guess) { guess_ = std::move(guess); }

  /// Forgets every identity and the user (e.g. after the camera moved a lot or a new session).
  void reset();
  /// Forgets the people tracked and the user but not the identities given out: whoever the next
  /// search finds gets a new identity (after a scene cut, the person there is not the user of before).
  /// The next search covers the whole frame and starts the tiles' scan over.
  void forgetPeople();

  const PersonFinderOptions& options() const { return options_; }

 private:
  struct Track {
    int id;
    cv::Rect2f box;       // last seen
    cv::Point2f velocity; // centre motion per frame
    float score;
    float best_score = score;  // the best box of this identity: user_start_score is checked against it
    int frames_seen = 1;
    int missed = 0;       // consecutive frames unseen although its predicted centre was searched
    int missed_searches = 0;  // the searches those frames were counted on
    int unseen = 0;       // consecutive frames unseen at all
  };

  struct Region {
    cv::Rect rect;
    bool tile;    // a tile drops boxes cut by its inner edges; the full frame and user window keep all
    bool window;  // the tracked user's window (weaker boxes accepted)
    int input_size;  // detector net input side; 0 = the detector's own
  };
  /// This frame's regions; advances the round-robin tile cursor.
  std::vector<Region> planRegions(cv::Size frame);
  cv::Rect2f predicted(const Track& track) const;
  /// UserPolicy::Gesturing on a search with several people: chooses a user when none is tracked, or
  /// hands over from a tracked user who reads NONE (options' gesture_handover).
  /// Records in `out` whom the guess read and how long it took.
  void chooseByGesture(const cv::Mat& bgr, const std::vector<PersonDetection>& people, const std::vector<int>& id_of,
                       const std::vector<bool>& may_lead, bool user_alive, FoundPeople& out);

  SizedDetectFn detect_;
  GestureGuess guess_;
  PersonFinderOptions options_;
  std::vector<Track> tracks_;
  int next_id_ = 0;
  int user_id_ = -1;
  long frame_index_ = 0;
  int next_tile_ = 0;        // position in tile_order_ of the next tile to scan
  std::vector<int> tile_order_;  // tile indices (row-major) in the order scanned
  cv::Size frame_size_;
};

}  // namespace urgr
