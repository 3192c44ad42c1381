// evaluator_node: measures the running graph. Matches each urgr/gesture (GestureStamped) to the
// urgr/GestureLabel with the same header.stamp; a label whose frame never got an answer is a dropped
// frame (the recognizer's queue of one skipped it, or refused it). Writes the urgr_eval report
// (report.json, CSVs, summary.md, plots) at shutdown, and on the ~write_report service (a snapshot
// while running). See docs/PARAMETERS.md.
#include <cmath>
#include <filesystem>
#include <limits>
#include <map>
#include <sstream>

#include <ros/ros.h>
#include <std_srvs/Trigger.h>

#include "urgr_ros/ros_params.hpp"
#include "urgr/GestureLabel.h"
#include "urgr/GestureStamped.h"
#include "urgr/common/error.hpp"
#include "urgr/data/evaluation.hpp"
#include "urgr/common/package_files.hpp"

namespace {

namespace fs = std::filesystem;

class EvaluatorNode {
 public:
  EvaluatorNode(ros::NodeHandle nh, ros::NodeHandle pnh)
      : report_dir_(fs::absolute(urgr_ros::param(pnh, "report_dir", "urgr_live_report")).string()),
        match_window_(urgr_ros::param(pnh, "match_window", 5.0)),
        plots_(urgr_ros::param(pnh, "plots", true)),
        evaluation_(options(pnh)) {
    urgr_ros::requireInRange(pnh, "match_window", match_window_, 0.1, 3600);
    label_sub_ = nh.subscribe("urgr/label", 1000, &EvaluatorNode::onLabel, this);
    gesture_sub_ = nh.subscribe("urgr/gesture", 1000, &EvaluatorNode::onGesture, this);
    timer_ = nh.createTimer(ros::Duration(1.0), [this](const ros::TimerEvent&) { settle(false); });
    write_service_ = pnh.advertiseService("write_report", &EvaluatorNode::onWriteReport, this);
    ROS_INFO("evaluator: matching %s to %s by stamp; report at shutdown in %s", gesture_sub_.getTopic().c_str(),
             label_sub_.getTopic().c_str(), report_dir_.c_str());
  }

  /// Everything still waiting is settled (labels without answer = dropped) and the report written.
  void finish() { writeReport(true); }

 private:
  bool onWriteReport(std_srvs::Trigger::Request&, std_srvs::Trigger::Response& response) {
    response.success = writeReport(false);
    response.message = response.success ? report_dir_ + "/report.json" : "cannot write the report in " + report_dir_;
    return true;
  }

  // `final`: at shutdown every label still waiting is dropped; otherwise only those past the window.
  bool writeReport(bool final) {
    settle(final);
    nlohmann::json context;
    context["tool"] = "evaluator_node";
    context["mode"] = "live";
    context["input"] = label_sub_.getTopic() + " + " + gesture_sub_.getTopic();
    context["match_window_s"] = match_window_;
    context["results_without_label"] = results_without_label_;
    context["duplicate_results"] = duplicate_results_;
    context["user_identities"] = urgr::toJson(urgr::countUserIdentities(evaluation_.frames()));
    try {
      urgr::writeReport(report_dir_, evaluation_, context);
    } catch (const urgr::Error& e) {
      ROS_ERROR("evaluator: %s", e.what());
      return false;
    }
    const urgr::EvaluationSummary s = evaluation_.summarize();
    const auto pct = [](const std::optional<double>& v) { return v ? 100.0 * *v : std::nan(""); };
    // stdout, not only the log: roslaunch is shutting down and the user wants this line.
    std::printf("evaluator: %ld labelled frames, %ld answered, %ld dropped (%.1f%%), %ld answers without label; "
                "accuracy %.1f%%, detection rate %.1f%%; report in %s\n",
                s.labelled, s.processed, s.dropped, pct(s.drop_rate), results_without_label_, pct(s.accuracy),
                pct(s.detection_rate), report_dir_.c_str());
    if (final && plots_) {
      const std::string why = urgr::plotReport(report_dir_, urgr::packageScript("plot_report.py", std::string(URGR_SOURCE_DIR) + "/scripts"));
      if (!why.empty()) std::printf("evaluator: no plots: %s\n", why.c_str());
    }
    std::fflush(stdout);
    return true;
  }

  static urgr::EvaluationOptions options(const ros::NodeHandle& pnh) {
    urgr::EvaluationOptions o;
    const std::string bins = urgr_ros::param(pnh, "bins", "");
    if (!bins.empty()) {
      try {
        o.bins = urgr::parseDistanceBins(bins);
      } catch (const urgr::Error& e) {
        throw urgr::Error("parameter " + pnh.resolveName("bins") + ": " + e.what());
      }
    }
    return o;
  }

  void onLabel(const urgr::GestureLabelConstPtr& label) {
    if (!urgr::gestureFromId(label->gesture)) {
      ROS_WARN_THROTTLE(5, "evaluator: label at %.3f has gesture id %u (not 0..5): ignored", label->header.stamp.toSec(),
                        label->gesture);
      return;
    }
    labels_[label->header.stamp] = label;
    match(label->header.stamp);
  }

  void onGesture(const urgr::GestureStampedConstPtr& gesture) {
    if (!results_.emplace(gesture->header.stamp, Answer{gesture, ros::Time::now()}).second) ++duplicate_results_;
    newest_result_ = std::max(newest_result_, gesture->header.stamp);
    match(gesture->header.stamp);
  }

  void match(const ros::Time& stamp) {
    const auto label = labels_.find(stamp);
    const auto result = results_.find(stamp);
    if (label == labels_.end() || result == results_.end()) return;
    evaluation_.add(outcome(*label->second, result->second.message.get()));
    labels_.erase(label);
    results_.erase(result);
  }

  // A label older than the newest answer by more than the window will not be answered any more (the
  // recognizer answers frames in stamp order); an answer whose label has not come within the window
  // after it arrived has none.
  void settle(bool everything) {
    if (everything || newest_result_.toSec() > match_window_) {
      const ros::Time horizon = everything ? ros::TIME_MAX : newest_result_ - ros::Duration(match_window_);
      for (auto it = labels_.begin(); it != labels_.end() && (everything || it->first < horizon);) {
        evaluation_.add(outcome(*it->second, nullptr));
        it = labels_.erase(it);
      }
    }
    const ros::Time now = ros::Time::now();
    for (auto it = results_.begin(); it != results_.end();) {
      if (everything || it->second.received + ros::Duration(match_window_) < now) {
        ++results_without_label_;
        evaluation_.addUnlabelled();
        it = results_.erase(it);
      } else {
        ++it;
      }
    }
  }

  static urgr::FrameOutcome outcome(const urgr::GestureLabel& label, const urgr::GestureStamped* result) {
    urgr::FrameOutcome o;
    std::ostringstream id;
    id << label.header.stamp;
    o.id = id.str();
    o.truth = *urgr::gestureFromId(label.gesture);
    o.true_distance_m = std::isfinite(label.distance) ? label.distance : std::numeric_limits<double>::quiet_NaN();
    o.arm = label.arm;
    if (result == nullptr) {
      o.dropped = true;
      return o;
    }
    o.user_found = result->user_found;
    o.user_id = result->user_found ? result->user_id : -1;
    o.classified = !result->probabilities.empty();
    o.enhanced = result->enhanced;
    o.predicted = urgr::gestureFromId(result->gesture).value_or(urgr::Gesture::None);
    o.confidence = result->confidence;
    o.estimated_distance_m = result->distance;
    const auto& t = result->timings;
    o.stage_ms = {{"convert", t.convert_ms}, {"detect", t.detect_ms}, {"total", t.total_ms}};
    if (o.user_found && (o.classified || o.enhanced)) o.stage_ms["crop"] = t.crop_ms;
    if (o.enhanced) o.stage_ms["enhance"] = t.enhance_ms;
    if (o.classified) o.stage_ms["classify"] = t.classify_ms;
    return o;
  }

  std::string report_dir_;
  double match_window_;
  bool plots_;
  urgr::Evaluation evaluation_;
  ros::Subscriber label_sub_, gesture_sub_;
  ros::Timer timer_;
  ros::ServiceServer write_service_;
  std::map<ros::Time, urgr::GestureLabelConstPtr> labels_;
  struct Answer {
    urgr::GestureStampedConstPtr message;
    ros::Time received;
  };
  std::map<ros::Time, Answer> results_;
  ros::Time newest_result_;
  long results_without_label_ = 0;
  long duplicate_results_ = 0;
};

}  // namespace

int main(int argc, char** argv) {
  ros::init(argc, argv, "evaluator");
  ros::NodeHandle nh, pnh("~");
  try {
    EvaluatorNode evaluator(nh, pnh);
    ros::spin();
    evaluator.finish();
  } catch (const std::exception& e) {
    ROS_FATAL("evaluator: %s", e.what());
    return 1;
  }
  return 0;
}
