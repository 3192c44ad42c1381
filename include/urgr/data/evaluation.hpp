// Accuracy of the recognizer against ground truth, as the paper reports it (overall, per distance
// range and per metre, confusion matrices) plus what a deployment needs to trust it (detection rate,
// dropped frames, per-stage latency). urgr_eval (offline) and the evaluator node (live) both fill an
// Evaluation and write the same report with writeReport().
#pragma once

#include <array>
#include <cstddef>
#include <map>
#include <optional>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>
#include <opencv2/core/types.hpp>

#include "urgr/common/gesture.hpp"

namespace urgr {

/// Distances in [low, high) metres; the last bin of a list also holds its upper edge (28 m falls
/// into 25-28), like training/urgr_train/dataset.py's distance_bin().
struct DistanceBin {
  double low = 0;
  double high = 0;
  std::string label() const;  // "2-5", "12.5-15"
};

/// The paper's ranges: 2-5, 5-10, 10-15, 15-20, 20-25, 25-28 m.
std::vector<DistanceBin> defaultDistanceBins();

/// Parses "2-5,5-10,10-15": ascending, non-overlapping, low < high. Throws urgr::Error naming the
/// text and the offending bin.
std::vector<DistanceBin> parseDistanceBins(const std::string& text);

/// Confusion counts, rows = true gesture id, columns = predicted gesture id.
using ConfusionMatrix = std::array<std::array<long, kGestureCount>, kGestureCount>;

/// One labelled frame and what the recognizer made of it.
struct FrameOutcome {
  std::string id;                 // image path or stamp, for frames.csv
  Gesture truth = Gesture::None;
  double true_distance_m = 0;     // NaN when the label has none (left out of the distance tables)
  std::string arm;                // "left", "right" or "" (from the label)
  bool dropped = false;           // no result for this frame (refused by the recognizer, or never
                                  // answered in live mode): counted, left out of accuracy and latency
  bool user_found = false;
  int user_id = -1;               // the user's identity across the clip's frames; -1 (urgr::kNoUser)
                                  // when no user was found
  bool classified = false;
  bool enhanced = false;
  Gesture predicted = Gesture::None;  // None when no user was found or nothing classified
  double confidence = 0;
  double estimated_distance_m = 0;    // NaN when unknown
  // Whether the recognizer took the labelled person for the user: a dataset label's person box and
  // the box of the person the recognizer chose (both frame pixels; empty when the label has none or
  // no user was found). A bystander chosen instead is a different failure from a misread gesture,
  // and it can score as right (a bystander's NONE on a NONE frame).
  std::optional<cv::Rect2d> true_box;
  std::optional<cv::Rect2d> user_box;
  std::vector<cv::Rect2d> person_boxes;  // every person found, the user among them
  // Milliseconds of each stage that ran on this frame ("detect", "crop", "enhance", "classify",
  // "total", live: "convert"); a stage that did not run is absent, so its statistics only count
  // the frames where it ran.
  std::map<std::string, double> stage_ms;
};

struct ClassMetrics {
  long support = 0;    // frames whose truth is this class
  long predicted = 0;  // frames predicted as this class
  long true_positives = 0;
  std::optional<double> precision, recall, f1;  // empty when undefined (0/0)
};

struct BinMetrics {
  DistanceBin bin;
  long frames = 0;     // processed (not dropped) labelled frames in the bin
  long correct = 0;
  long detected = 0;   // frames where a user was found
  long dropped = 0;
  std::optional<double> accuracy, detection_rate;  // empty for an empty bin
  ConfusionMatrix confusion{};
};

struct LatencyStats {
  long count = 0;
  double median = 0, p95 = 0, mean = 0, max = 0;
};

struct EvaluationOptions {
  std::vector<DistanceBin> bins = defaultDistanceBins();
  int per_metre_max = 28;  // per-metre bins [k, k+1) for k = 0 .. per_metre_max - 1
  // The user is the labelled person when their boxes overlap by at least this IoU (detector boxes
  // and rendered boxes of one person agree to ~0.7-0.9; two people side by side rarely reach 0.5).
  double same_person_iou = 0.5;
};

/// Intersection over union of two boxes; 0 when either is empty.
double boxIou(const cv::Rect2d& a, const cv::Rect2d& b);

/// How the tracker's user identity ran through a clip's frames (in order): a clip of one performer
/// ideally has one identity; every change is the user lost and found again as someone new, or a
/// handover. Frames without a user (or dropped) neither count nor break a run.
struct UserIdentityRuns {
  long frames_with_user = 0;
  long distinct = 0;  // identities that were the user
  long changes = 0;   // frames whose user is another identity than the last frame with a user
};
UserIdentityRuns countUserIdentities(const std::vector<FrameOutcome>& frames);
/// {"frames_with_user", "distinct", "changes"}: report.json's run.user_identities.
nlohmann::json toJson(const UserIdentityRuns& runs);

/// Which person the recognizer took for the user, over the processed frames whose label has a
/// person box and where a user was found.
struct UserIdentityStats {
  long checked = 0;             // frames with both boxes
  long labelled_person = 0;     // the user's box is the labelled person's (IoU >= same_person_iou)
  long other_person = 0;        // checked - labelled_person: a bystander, a passer-by or a false box
  long correct_as_other = 0;    // of other_person: scored right anyway (e.g. NONE read off a bystander)
  long passed_over = 0;         // of other_person: the labelled person was found too, and not chosen
  std::optional<double> labelled_rate;  // labelled_person / checked
};

struct EvaluationSummary {
  long labelled = 0;       // frames with a label (processed + dropped)
  long processed = 0;
  long dropped = 0;
  long unlabelled = 0;     // frames that had no label (not scored)
  long correct = 0;
  long detected = 0;
  long without_distance = 0;   // processed frames whose label has no distance
  long outside_bins = 0;       // processed frames with a distance outside every bin
  std::optional<double> accuracy;        // correct / processed
  std::optional<double> detection_rate;  // detected / processed
  std::optional<double> drop_rate;       // dropped / labelled
  ConfusionMatrix confusion{};
  std::array<ClassMetrics, kGestureCount> per_class{};
  std::optional<double> macro_f1;        // mean F1 over classes where it is defined
  std::vector<BinMetrics> per_bin;
  std::vector<BinMetrics> per_metre;
  std::map<std::string, LatencyStats> latency_ms;
  UserIdentityStats user_identity;
};

class Evaluation {
 public:
  explicit Evaluation(EvaluationOptions options = {});

  void add(const FrameOutcome& outcome);
  /// A frame that had no label: counted so the report can say how many were not scored.
  void addUnlabelled() { ++unlabelled_; }

  EvaluationSummary summarize() const;
  const std::vector<FrameOutcome>& frames() const { return frames_; }
  const EvaluationOptions& options() const { return options_; }

 private:
  EvaluationOptions options_;
  std::vector<FrameOutcome> frames_;
  long unlabelled_ = 0;
};

/// Linear interpolation between closest ranks (numpy's default), q in [0, 1]; `values` need not be
/// sorted. Throws urgr::Error on an empty list.
double percentile(std::vector<double> values, double q);

/// The whole summary as JSON (nulls where a rate is undefined); `context` (tool, models, input,
/// ...) is stored under "run".
nlohmann::json summaryToJson(const EvaluationSummary& summary, const nlohmann::json& context);

/// Writes into `folder` (created): report.json, summary.md, frames.csv, per_bin.csv, per_metre.csv,
/// per_class.csv, confusion.csv, confusion_per_bin.csv, latency.csv. Each file is written to a
/// temporary name and renamed, so a reader never sees half a report. Throws urgr::Error naming the
/// file that cannot be written.
void writeReport(const std::string& folder, const Evaluation& evaluation, const nlohmann::json& context);

/// Runs `script` (scripts/plot_report.py) with /usr/bin/python3 on a report folder to draw its PNG
/// plots. Returns "" on success, else why there are no plots (script missing, matplotlib missing
/// for /usr/bin/python3, the script failed), for the caller to say.
std::string plotReport(const std::string& folder, const std::string& script);

/// The short Markdown summary (also summary.md).
std::string summaryMarkdown(const EvaluationSummary& summary, const nlohmann::json& context);

}  // namespace urgr
