// The two-stage gesture classifier (training/README.md 'Hand stage'): classifiers of the whole
// person crop never found the hand (a few pixels of a 96-px crop), so a locator first finds the
// gesturing hand in the person crop, and a classifier then reads a square crop of the full-resolution
// frame around it, together with the locator's person-level features (which arm, where it points).
// Both nets are exported by training/export_onnx.py; their sidecars describe how they fit together.
#pragma once

#include <optional>
#include <string>
#include <utility>
#include <vector>

#include <opencv2/core.hpp>
#include <opencv2/dnn.hpp>

#include "urgr/perception/gesture_classifier.hpp"
#include "urgr/models/model_sidecar.hpp"

namespace urgr {

struct HandLocation {
  cv::Point2d centre;                 // frame pixels: the heat map's peak (heatPeakPoint(), the classifier's rule)
  int cell = -1;                      // the peak's row-major index (row = y), first maximum on ties
  float confidence = 0;               // the peak's softmax probability over the grid (diagnostic)
  std::vector<float> features;        // the locator's `features`, as the hand classifier takes them
  std::vector<float> person_logits;   // the locator's guess from the person crop alone (diagnostic)
  std::vector<float> heatmap;         // the G*G heat map's logits (row-major), as the net gave them
};

/// Where the body pose puts the user's hands (pose_reading.hpp poseHands()), read as a prior on the
/// locator's heat map: the locator (trained on renders) still chooses the hand, but a cell near a
/// hand the pose net (trained on real people) sees gains up to `gain` logits, so that a heat-map peak
/// on the feet or the background loses to a weaker one at a wrist.
struct HandPrior {
  std::vector<cv::Point2f> hands;  // frame pixels
  std::vector<float> weights;      // one per hand, in [0, 1] (the keypoints' scores)
  double gain = 0;                 // logits added at a hand with weight 1; 0: no prior
  double sigma_over_box_height = 0.1;  // the bump's standard deviation over the person box height

  bool active() const { return gain > 0 && !hands.empty(); }
};

/// heatmap[c] + gain * max_k weight_k * exp(-d_k(c)^2 / (2 sigma^2)), d_k(c) the frame distance from
/// cell c's centre (HandLocator::cellCentre over crop_region) to hand k, sigma = sigma_over_box_height
/// x box_height. Non-finite hands are skipped. Throws urgr::Error when the heat map is not G*G values,
/// hands and weights differ in count, or gain / sigma is negative or not finite.
std::vector<float> withHandPrior(const std::vector<float>& heatmap, int grid, const cv::Rect& crop_region,
                                 double box_height, const HandPrior& prior);

/// The frame point of a G x G heat map's peak over `crop_region` (the hand classifier sidecar's
/// `hand_crop.centre`): the first arg-max cell's centre for window_radius 0 ("hand_locator_argmax");
/// for r > 0 ("hand_locator_window_mean") the softmax-weighted mean of the cell centres in the
/// (2r+1)^2 window around that cell, clipped at the grid's edge (training/urgr_train/hand_dataset.py
/// heat_peak_point, the same). The cell centre alone is up to ~0.7 cell off the hand; the window
/// mean lets the hand crop be centred finer than the grid. Throws urgr::Error on a heat map that is
/// not G*G finite values or a negative radius.
cv::Point2d heatPeakPoint(const std::vector<float>& heatmap, int grid, const cv::Rect& crop_region, int window_radius);

/// models/hand_locator.onnx: person crop -> heat map over a G x G grid laid over the crop region,
/// person-crop logits and features.
class HandLocator {
 public:
  /// Loads `onnx_path` and its sidecar and runs it once. Throws urgr::Error naming the file when
  /// either is missing or corrupt, the sidecar is not a hand locator's, or the graph's outputs do not
  /// have the sizes the sidecar gives.
  explicit HandLocator(const std::string& onnx_path);

  /// The graph's outputs heatmap [1, G*G], logits [1, classes], features [1, F] for a BGR 8-bit person
  /// crop (any size; resized to the input as in training): what the parity tests compare.
  std::vector<cv::Mat> forwardTensors(const cv::Mat& crop_bgr);

  /// The hand in a person crop cut from `crop_region` (frame pixels, urgr::cropRegion()); its centre
  /// by heatPeakPoint() with `window_radius`. With `mirror_average` (the hand classifier sidecar's
  /// hand_crop.locator_mirror_average) the net also runs on the mirror image of its input, and every
  /// output is the mean of the two reads, the second heat map mirrored back (column j <-> G-1-j):
  /// training/urgr_train/hand_stage.py run_locator, the same. One forward pass on a batch of the two
  /// (about twice the locator's time in urgr_bench: 9 -> 18 ms); throws urgr::Error when the graph
  /// does not take a batch of two.
  HandLocation locate(const cv::Mat& crop_bgr, const cv::Rect& crop_region, int window_radius = 0,
                      bool mirror_average = false);

  /// The frame point cell (row i, col j) stands for: (x0 + (j + 0.5) / G * w, y0 + (i + 0.5) / G * h).
  cv::Point2d cellCentre(int cell, const cv::Rect& crop_region) const;

  int grid() const { return grid_; }
  int featureSize() const { return feature_size_; }
  /// Whether the net was trained on HQ-Net-restored crops (sidecar training.sr_front.model "hqnet",
  /// train_hand.py --sr-model hqnet): then the Recognizer refuses to run it without an HQ-Net.
  bool trainedBehindHqNet() const { return trained_behind_hqnet_; }
  cv::Size inputSize() const { return {sidecar_.input.width, sidecar_.input.height}; }
  const ModelSidecar& sidecar() const { return sidecar_; }

 private:
  std::vector<cv::Mat> forwardBlob(const cv::Mat& blob);
  /// The blob and its mirror image as one batch of two, or as two passes where the sidecar's
  /// input.max_batch is 1; the outputs laid out as the batch's (sample 0, then sample 1).
  std::vector<cv::Mat> forwardWithMirrorImage(const cv::Mat& blob);
  void readTrainedSrFront();

  ModelSidecar sidecar_;
  cv::dnn::Net net_;
  std::vector<cv::String> output_names_;  // heatmap, logits, features (graph output names)
  int grid_ = 0;
  int feature_size_ = 0;
  bool trained_behind_hqnet_ = false;
};

/// What a hand classifier's sidecar records of the locator it was fused for
/// (inputs.person_features.locator_probe, training/urgr_train/hand_stage.py locator_probe): that
/// locator's features on locatorProbeImage(). The classifier reads a locator's features, and another
/// locator's (retrained, or of another run) mean nothing to it even when their count matches.
struct LocatorProbe {
  std::vector<float> features;
  double tolerance = 0;  // a feature fits within tolerance * max(1, max |recorded feature|)
};

/// The probe image of pattern "urgr_probe_v1": BGR 8-bit, pixel (x, y) channel c (0 = B) =
/// (3x + 5y + 80c) mod 256; hand_stage.probe_image draws the same.
cv::Mat locatorProbeImage(cv::Size size);

/// models/hand_classifier.onnx: hand crop + the locator's features -> gesture logits.
class HandClassifier {
 public:
  /// Loads `onnx_path` and its sidecar and runs it once. Throws urgr::Error naming the file when
  /// either is missing or corrupt, or the sidecar lacks a valid "hand_crop" or "inputs" block.
  explicit HandClassifier(const std::string& onnx_path);

  /// The graph's logits (sidecar class order) for a BGR 8-bit hand crop and the locator's features.
  /// Throws urgr::Error when person_features does not have featureSize() values.
  std::vector<float> rawScores(const cv::Mat& hand_bgr, const std::vector<float>& person_features);
  /// Softmax of rawScores(), indexed by gesture id, as GestureClassifier::classify().
  GestureScores classify(const cv::Mat& hand_bgr, const std::vector<float>& person_features);

  double sideOverBoxHeight() const { return side_over_box_height_; }
  /// The heat-map peak rule it was trained on (hand_crop.centre): 0 for "hand_locator_argmax", else
  /// hand_crop.window_radius of "hand_locator_window_mean".
  int centreWindowRadius() const { return centre_window_radius_; }
  /// Whether its fusion was chosen with the locator read on the person crop and its mirror image
  /// (hand_crop.locator_mirror_average; false when the sidecar predates the key).
  bool locatorMirrorAverage() const { return locator_mirror_average_; }
  /// The locator it was fused for (inputs.person_features.locator_probe); empty for sidecars that
  /// predate the probe (training/pair_hand_models.py adds it).
  const std::optional<LocatorProbe>& locatorProbe() const { return locator_probe_; }
  int inputSize() const { return sidecar_.input.width; }
  int featureSize() const { return feature_size_; }
  const ModelSidecar& sidecar() const { return sidecar_; }

 private:
  ModelSidecar sidecar_;
  cv::dnn::Net net_;
  std::string features_input_;
  std::string output_name_;
  int feature_size_ = 0;
  double side_over_box_height_ = 0;
  int centre_window_radius_ = 0;
  bool locator_mirror_average_ = false;
  std::optional<LocatorProbe> locator_probe_;
};

/// How the hand stage reads the locator: as the classifier sidecar says (hand_crop.locator_mirror_average:
/// the fusion weight was chosen under that reading), or with the mirror read forced on or off
/// (urgr_node's ~hand_mirror_read "model" | "on" | "off"). The mirror read doubles the locator's cost
/// (~9 -> ~18 ms a frame, docs/BENCHMARKS.md); off trades ~2 points on the synthetic test for it.
enum class MirrorRead { kAsModel, kOn, kOff };
/// "model", "on", "off"; throws urgr::Error naming the parameter on anything else.
MirrorRead mirrorReadFromName(const std::string& name);
const char* mirrorReadName(MirrorRead read);

/// A part of a frame kept for the hand crop: `pixels` copied from `origin` of a frame of `frame_size`.
struct FramePart {
  cv::Mat pixels;
  cv::Point origin;
  cv::Size frame_size;
};

/// The hand located in the person crop and its crop of the frame, ready for the hand classifier.
struct LocatedHand {
  HandLocation location;
  cv::Rect region;  // the hand crop rule's square, frame pixels (may reach past the frame)
  cv::Mat crop;     // that square at the hand classifier's input size
  bool centred_on_given = false;  // the square is centred on locateHand()'s `centre`, not a heat-map peak
  bool prior_moved = false;       // the pose prior moved the peak to another cell than the locator's own
};

/// Locator and classifier, checked at start-up to fit each other.
class HandStage {
 public:
  /// Loads both models. Throws urgr::Error naming the file(s) when one fails to load or they do not
  /// fit (the locator's feature count differs from the classifier's person_features size, the
  /// classifier records another locator than this one (its locator probe), the classifier's centre
  /// window does not fit in the locator's grid, or the classifier asks for the mirror read and the
  /// locator graph cannot run it).
  HandStage(const std::string& locator_onnx, const std::string& classifier_onnx,
            MirrorRead mirror_read = MirrorRead::kAsModel);

  /// Whether locateHand() reads the locator with its mirror image (the sidecar's choice or the override).
  bool mirrorRead() const { return mirror_read_; }

  /// The part of `frame` any hand crop of a user in `crop_region` with a box `box_height` px tall can
  /// read (its centre lies in the crop region), copied: the caller may reuse the frame's buffer.
  FramePart keepFramePart(const cv::Mat& frame, const cv::Rect& crop_region, double box_height) const;

  /// Locator on the person crop, then the hand crop rule on `frame_part` (keepFramePart() of the frame),
  /// centred on `centre` (frame pixels, e.g. the pose's hand) when given and finite, else on the peak
  /// of the locator's heat map with `prior` added (withHandPrior(); the locator's own peak when the
  /// prior is not active). location.centre and cell are the peak used.
  LocatedHand locateHand(const cv::Mat& person_crop, const cv::Rect& crop_region, double box_height,
                         const FramePart& frame_part, std::optional<cv::Point2f> centre = std::nullopt,
                         const HandPrior& prior = {});

  /// The peak of `location`'s heat map with `prior` added, as locateHand() places it (frame pixels),
  /// and its cell.
  std::pair<cv::Point2d, int> priorPeak(const HandLocation& location, const cv::Rect& crop_region, double box_height,
                                        const HandPrior& prior) const;

  /// The hand crop rule's square (frame pixels) around `centre` for a person box `box_height` tall.
  cv::Rect handRegionAt(const cv::Point2d& centre, double box_height) const;

  /// The hand classifier on a located hand.
  GestureScores classify(const LocatedHand& hand);

  /// Whether the classifier's sidecar recorded its locator, and this one matched (false: a sidecar
  /// without a locator probe, so the pair was not checked; a mismatch throws at construction).
  bool pairChecked() const { return pair_checked_; }

  /// One line for start-up logs: the files, grid, hand crop rule, whether the pair was checked.
  std::string describe() const;

  HandLocator& locator() { return locator_; }
  const HandLocator& locator() const { return locator_; }
  HandClassifier& classifier() { return classifier_; }
  const HandClassifier& classifier() const { return classifier_; }

 private:
  HandLocator locator_;
  HandClassifier classifier_;
  bool mirror_read_ = false;
  bool pair_checked_ = false;
};

}  // namespace urgr
