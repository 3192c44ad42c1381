#include <cmath>
#include <filesystem>
#include <fstream>
#include <limits>
#include <sstream>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "urgr/data/behavior_replay.hpp"
#include "urgr/common/error.hpp"
#include "urgr/data/evaluation.hpp"

namespace {

namespace fs = std::filesystem;
using urgr::Gesture;

constexpr double kNoDistance = std::numeric_limits<double>::quiet_NaN();

urgr::FrameOutcome frame(Gesture truth, Gesture predicted, double distance, bool user_found = true) {
  urgr::FrameOutcome f;
  f.id = "f";
  f.truth = truth;
  f.predicted = user_found ? predicted : Gesture::None;
  f.true_distance_m = distance;
  f.user_found = user_found;
  f.classified = user_found;
  f.stage_ms = {{"total", 10.0}};
  return f;
}

urgr::FrameOutcome dropped(Gesture truth, double distance) {
  urgr::FrameOutcome f = frame(truth, Gesture::None, distance, false);
  f.dropped = true;
  f.stage_ms.clear();
  return f;
}

std::size_t id(Gesture g) { return static_cast<std::size_t>(urgr::gestureId(g)); }

std::string readFile(const fs::path& path) {
  std::ifstream in(path);
  std::stringstream text;
  text << in.rdbuf();
  return text.str();
}

// A known mix: 3 m (bin 2-5): 2 frames, 1 right; 12 m (10-15): 3 frames, 2 right, one not detected;
// 27 m and exactly 28 m (25-28): both right; 40 m: outside every bin; one without distance; one
// dropped at 3 m.
urgr::Evaluation knownEvaluation() {
  urgr::Evaluation e;
  e.add(frame(Gesture::Stop, Gesture::Stop, 3.2));
  e.add(frame(Gesture::Stop, Gesture::ThumbsUp, 3.9));
  e.add(frame(Gesture::Pointing, Gesture::Pointing, 12.0));
  e.add(frame(Gesture::Pointing, Gesture::Pointing, 14.99));
  e.add(frame(Gesture::Beckoning, Gesture::Beckoning, 12.5, /*user_found=*/false));  // undetected: predicted none
  e.add(frame(Gesture::ThumbsDown, Gesture::ThumbsDown, 27.0));
  e.add(frame(Gesture::None, Gesture::None, 28.0));
  e.add(frame(Gesture::ThumbsUp, Gesture::Stop, 40.0));
  e.add(frame(Gesture::ThumbsUp, Gesture::ThumbsUp, kNoDistance));
  e.add(dropped(Gesture::Stop, 3.0));
  e.addUnlabelled();
  e.addUnlabelled();
  return e;
}

TEST(Evaluation, ExactConfusionMatrixAndCounts) {
  const auto s = knownEvaluation().summarize();
  EXPECT_EQ(s.labelled, 10);
  EXPECT_EQ(s.processed, 9);
  EXPECT_EQ(s.dropped, 1);
  EXPECT_EQ(s.unlabelled, 2);
  EXPECT_EQ(s.correct, 6);
  EXPECT_EQ(s.detected, 8);
  EXPECT_EQ(s.without_distance, 1);
  EXPECT_EQ(s.outside_bins, 1);
  ASSERT_TRUE(s.accuracy);
  EXPECT_DOUBLE_EQ(*s.accuracy, 6.0 / 9.0);
  EXPECT_DOUBLE_EQ(*s.detection_rate, 8.0 / 9.0);
  EXPECT_DOUBLE_EQ(*s.drop_rate, 0.1);

  urgr::ConfusionMatrix expected{};
  expected[id(Gesture::Stop)][id(Gesture::Stop)] = 1;
  expected[id(Gesture::Stop)][id(Gesture::ThumbsUp)] = 1;
  expected[id(Gesture::Pointing)][id(Gesture::Pointing)] = 2;
  expected[id(Gesture::Beckoning)][id(Gesture::None)] = 1;
  expected[id(Gesture::ThumbsDown)][id(Gesture::ThumbsDown)] = 1;
  expected[id(Gesture::None)][id(Gesture::None)] = 1;
  expected[id(Gesture::ThumbsUp)][id(Gesture::Stop)] = 1;
  expected[id(Gesture::ThumbsUp)][id(Gesture::ThumbsUp)] = 1;
  EXPECT_EQ(s.confusion, expected);
}

TEST(Evaluation, PerBinAccuracyDetectionAndClosedLastBin) {
  const auto s = knownEvaluation().summarize();
  ASSERT_EQ(s.per_bin.size(), 6u);
  const auto& near = s.per_bin[0];
  EXPECT_EQ(near.bin.label(), "2-5");
  EXPECT_EQ(near.frames, 2);
  EXPECT_EQ(near.dropped, 1);
  EXPECT_DOUBLE_EQ(*near.accuracy, 0.5);
  EXPECT_DOUBLE_EQ(*near.detection_rate, 1.0);
  EXPECT_FALSE(s.per_bin[1].accuracy) << "an empty bin has no accuracy, not 0";
  const auto& mid = s.per_bin[2];
  EXPECT_EQ(mid.frames, 3);
  EXPECT_DOUBLE_EQ(*mid.accuracy, 2.0 / 3.0);
  EXPECT_DOUBLE_EQ(*mid.detection_rate, 2.0 / 3.0);
  EXPECT_EQ(mid.confusion[id(Gesture::Beckoning)][id(Gesture::None)], 1);
  const auto& far = s.per_bin[5];
  EXPECT_EQ(far.bin.label(), "25-28");
  EXPECT_EQ(far.frames, 2) << "28.0 m belongs to the last bin";
  EXPECT_DOUBLE_EQ(*far.accuracy, 1.0);

  ASSERT_EQ(s.per_metre.size(), 28u);
  EXPECT_EQ(s.per_metre[3].frames, 2);
  EXPECT_EQ(s.per_metre[12].frames, 2);
  EXPECT_EQ(s.per_metre[14].frames, 1);
  EXPECT_EQ(s.per_metre[27].frames, 1) << "28.0 m is past the last per-metre bin [27, 28)";
}

TEST(Evaluation, PerClassPrecisionRecallF1) {
  const auto s = knownEvaluation().summarize();
  const auto& stop = s.per_class[id(Gesture::Stop)];  // truth: stop, thumbs_up; predicted as stop: stop, thumbs_up
  EXPECT_EQ(stop.support, 2);
  EXPECT_EQ(stop.predicted, 2);
  EXPECT_DOUBLE_EQ(*stop.precision, 0.5);
  EXPECT_DOUBLE_EQ(*stop.recall, 0.5);
  EXPECT_DOUBLE_EQ(*stop.f1, 0.5);
  const auto& none = s.per_class[id(Gesture::None)];  // 1 true none + the undetected beckoning
  EXPECT_DOUBLE_EQ(*none.precision, 0.5);
  EXPECT_DOUBLE_EQ(*none.recall, 1.0);
  EXPECT_NEAR(*none.f1, 2.0 / 3.0, 1e-12);
  const auto& beckoning = s.per_class[id(Gesture::Beckoning)];
  EXPECT_FALSE(beckoning.precision) << "never predicted: precision undefined";
  EXPECT_DOUBLE_EQ(*beckoning.recall, 0.0);
  EXPECT_FALSE(beckoning.f1);
}

TEST(Evaluation, BinsAreConfigurable) {
  urgr::EvaluationOptions options;
  options.bins = urgr::parseDistanceBins("0-10,10-30");
  options.per_metre_max = 5;
  urgr::Evaluation e(options);
  e.add(frame(Gesture::Stop, Gesture::Stop, 9.99));
  e.add(frame(Gesture::Stop, Gesture::None, 10.0));
  e.add(frame(Gesture::Stop, Gesture::Stop, 30.0));
  const auto s = e.summarize();
  ASSERT_EQ(s.per_bin.size(), 2u);
  EXPECT_EQ(s.per_bin[0].frames, 1);
  EXPECT_EQ(s.per_bin[1].frames, 2);
  EXPECT_DOUBLE_EQ(*s.per_bin[1].accuracy, 0.5);
  EXPECT_EQ(s.per_metre.size(), 5u);
}

TEST(Evaluation, BadBinsNameTheBin) {
  const auto message = [](const std::string& text) {
    try {
      urgr::parseDistanceBins(text);
    } catch (const urgr::Error& e) {
      return std::string(e.what());
    }
    return std::string();
  };
  EXPECT_NE(message("2-5,4-8").find("4-8"), std::string::npos);
  EXPECT_NE(message("5-2").find("5-2"), std::string::npos);
  EXPECT_NE(message("abc").find("abc"), std::string::npos);
  EXPECT_NE(message("2-5x").find("2-5x"), std::string::npos);
  EXPECT_NE(message("").find("no bin"), std::string::npos);
  EXPECT_EQ(urgr::parseDistanceBins("2.5-5").front().label(), "2.5-5");
}

TEST(Evaluation, LatencyMedianAndP95OnlyOverFramesWhereTheStageRan) {
  urgr::Evaluation e;
  for (int i = 1; i <= 20; ++i) {
    auto f = frame(Gesture::Stop, Gesture::Stop, 5);
    f.stage_ms = {{"total", static_cast<double>(i)}};
    if (i <= 4) f.stage_ms["enhance"] = 100.0 * i;
    e.add(f);
  }
  e.add(dropped(Gesture::Stop, 5));
  const auto s = e.summarize();
  EXPECT_EQ(s.latency_ms.at("total").count, 20);
  EXPECT_DOUBLE_EQ(s.latency_ms.at("total").median, 10.5);
  EXPECT_DOUBLE_EQ(s.latency_ms.at("total").p95, 19.05);
  EXPECT_DOUBLE_EQ(s.latency_ms.at("total").max, 20);
  EXPECT_EQ(s.latency_ms.at("enhance").count, 4);
  EXPECT_DOUBLE_EQ(s.latency_ms.at("enhance").median, 250);
  EXPECT_EQ(s.latency_ms.count("classify"), 0u);
}

TEST(Evaluation, PercentileInterpolatesLikeNumpy) {
  EXPECT_DOUBLE_EQ(urgr::percentile({3, 1, 2}, 0.5), 2);
  EXPECT_DOUBLE_EQ(urgr::percentile({1, 2, 3, 4}, 0.5), 2.5);
  EXPECT_DOUBLE_EQ(urgr::percentile({7}, 0.95), 7);
  EXPECT_THROW(urgr::percentile({}, 0.5), urgr::Error);
}

TEST(Evaluation, EmptyEvaluationHasNoRates) {
  urgr::Evaluation e;
  e.addUnlabelled();
  const auto s = e.summarize();
  EXPECT_FALSE(s.accuracy);
  EXPECT_FALSE(s.macro_f1);
  const auto j = urgr::summaryToJson(s, {});
  EXPECT_TRUE(j["accuracy"].is_null());
  EXPECT_EQ(j["frames"]["unlabelled"], 1);
}

TEST(Evaluation, ReportFilesMatchTheSummary) {
  const fs::path folder = fs::temp_directory_path() / ("urgr_test_report_" + std::to_string(::getpid()));
  fs::remove_all(folder);
  urgr::writeReport(folder.string(), knownEvaluation(), {{"input", "known.bag"}, {"mode", "test"}});
  for (const char* name : {"report.json", "summary.md", "frames.csv", "per_bin.csv", "per_metre.csv", "per_class.csv",
                           "confusion.csv", "confusion_per_bin.csv", "latency.csv"}) {
    EXPECT_TRUE(fs::is_regular_file(folder / name)) << name;
  }
  const auto report = nlohmann::json::parse(readFile(folder / "report.json"));
  EXPECT_EQ(report["format"], "urgr-eval-report");
  EXPECT_EQ(report["run"]["input"], "known.bag");
  EXPECT_EQ(report["confusion"][id(Gesture::Pointing)][id(Gesture::Pointing)], 2);
  EXPECT_EQ(report["per_bin"][0]["bin"], "2-5");
  EXPECT_DOUBLE_EQ(report["per_bin"][0]["accuracy"].get<double>(), 0.5);
  EXPECT_TRUE(report["per_bin"][1]["accuracy"].is_null());
  EXPECT_EQ(report["frames"]["dropped"], 1);

  const std::string confusion = readFile(folder / "confusion.csv");
  EXPECT_EQ(confusion.substr(0, confusion.find('\n')),
            "true\\predicted,none,pointing,thumbs_down,thumbs_up,stop,beckoning");
  EXPECT_NE(confusion.find("\nstop,0,0,0,1,1,0\n"), std::string::npos) << confusion;
  const std::string per_bin = readFile(folder / "per_bin.csv");
  EXPECT_NE(per_bin.find("\n2-5,2,5,2,1,0.5,2,1,1\n"), std::string::npos) << per_bin;
  const std::string frames = readFile(folder / "frames.csv");
  EXPECT_EQ(std::count(frames.begin(), frames.end(), '\n'), 11) << "a header and one line per labelled frame";
  const std::string md = readFile(folder / "summary.md");
  EXPECT_NE(md.find("66.7%"), std::string::npos) << md;
  EXPECT_NE(md.find("2 without a label"), std::string::npos) << md;
  fs::remove_all(folder);
}

TEST(Evaluation, BoxIouOfKnownBoxes) {
  EXPECT_DOUBLE_EQ(urgr::boxIou({0, 0, 10, 10}, {0, 0, 10, 10}), 1.0);
  EXPECT_DOUBLE_EQ(urgr::boxIou({0, 0, 10, 10}, {5, 0, 10, 10}), 50.0 / 150.0);
  EXPECT_DOUBLE_EQ(urgr::boxIou({0, 0, 10, 10}, {20, 0, 10, 10}), 0.0);
  EXPECT_DOUBLE_EQ(urgr::boxIou({0, 0, 0, 10}, {0, 0, 0, 10}), 0.0) << "an empty box overlaps nothing";
}

// The user the recognizer chose against the labelled person: only frames with both boxes count, a
// bystander read as NONE on a NONE frame is right by the gesture and still another person.
TEST(Evaluation, UserIdentityCountsTheLabelledPersonAndOthers) {
  urgr::Evaluation e;
  const cv::Rect2d person(100, 100, 20, 60);
  auto with = [&](urgr::FrameOutcome f, std::optional<cv::Rect2d> user) {
    f.true_box = person;
    f.user_box = user;
    return f;
  };
  auto identified = with(frame(Gesture::Stop, Gesture::Stop, 10), cv::Rect2d(102, 98, 20, 62));  // the user,
  identified.user_id = 7;                                                                          // tracked as 7
  e.add(identified);
  e.add(with(frame(Gesture::Stop, Gesture::ThumbsUp, 10), cv::Rect2d(101, 100, 20, 60)));     // the user, misread
  e.add(with(frame(Gesture::None, Gesture::None, 10), cv::Rect2d(300, 90, 30, 90)));          // a bystander, right
  auto passed = with(frame(Gesture::Stop, Gesture::None, 10), cv::Rect2d(110, 100, 20, 60));  // IoU 1/3: another,
  passed.person_boxes = {cv::Rect2d(110, 100, 20, 60), cv::Rect2d(99, 101, 21, 60)};        // though the user was found
  e.add(passed);
  e.add(with(frame(Gesture::Stop, Gesture::None, 10, /*user_found=*/false), std::nullopt));   // nobody found
  e.add(frame(Gesture::Stop, Gesture::Stop, 10));                                              // no labelled box
  urgr::FrameOutcome lost = dropped(Gesture::Stop, 10);
  lost.true_box = person;
  lost.user_box = person;
  e.add(lost);  // dropped: not scored at all
  const auto s = e.summarize();
  EXPECT_EQ(s.user_identity.checked, 4);
  EXPECT_EQ(s.user_identity.labelled_person, 2);
  EXPECT_EQ(s.user_identity.other_person, 2);
  EXPECT_EQ(s.user_identity.correct_as_other, 1);
  EXPECT_EQ(s.user_identity.passed_over, 1) << "only the frame whose person list holds the labelled box";
  ASSERT_TRUE(s.user_identity.labelled_rate);
  EXPECT_DOUBLE_EQ(*s.user_identity.labelled_rate, 0.5);
  const auto j = urgr::summaryToJson(s, {});
  EXPECT_EQ(j["user_identity"]["other_person"], 2);
  EXPECT_DOUBLE_EQ(j["user_identity"]["labelled_rate"].get<double>(), 0.5);

  urgr::EvaluationOptions loose;
  loose.same_person_iou = 0.3;
  urgr::Evaluation e_loose(loose);
  for (const auto& f : e.frames()) e_loose.add(f);
  EXPECT_EQ(e_loose.summarize().user_identity.labelled_person, 3) << "IoU 1/3 is the same person at 0.3";

  const fs::path folder = fs::temp_directory_path() / ("urgr_test_identity_" + std::to_string(::getpid()));
  fs::remove_all(folder);
  urgr::writeReport(folder.string(), e, {});
  const std::string md = readFile(folder / "summary.md");
  EXPECT_NE(md.find("the labelled person in 50.0% (2/4)"), std::string::npos) << md;
  EXPECT_NE(md.find("another person in 2 (1 of them scored right all the same; in 1 the labelled person was found"),
            std::string::npos) << md;
  const std::string frames = readFile(folder / "frames.csv");
  EXPECT_NE(frames.find(",user_box_iou,user_id\n"), std::string::npos) << frames;
  EXPECT_NE(frames.find(",7\n"), std::string::npos) << "the tracked user's identity: " << frames;
  EXPECT_NE(frames.find(",0,\n"), std::string::npos) << "the bystander's IoU, no identity: " << frames;
  EXPECT_NE(frames.find(",0.333333,\n"), std::string::npos) << frames;
  fs::remove_all(folder);
}

TEST(Evaluation, UserIdentitiesCountRunsAcrossFramesWithoutAUser) {
  std::vector<urgr::FrameOutcome> frames;
  for (int id : {0, 0, -1, 0, 3, 3, -1, -1, 5, 3}) {
    urgr::FrameOutcome f = frame(Gesture::None, Gesture::None, 10, /*user_found=*/id >= 0);
    f.user_id = id;
    frames.push_back(f);
  }
  urgr::FrameOutcome lost = dropped(Gesture::None, 10);
  lost.user_found = true;  // whatever a dropped frame carries, it had no result
  lost.user_id = 9;
  frames.push_back(lost);
  const urgr::UserIdentityRuns runs = urgr::countUserIdentities(frames);
  EXPECT_EQ(runs.frames_with_user, 7);
  EXPECT_EQ(runs.distinct, 3);
  EXPECT_EQ(runs.changes, 3) << "0 -> 3, 3 -> 5, 5 -> 3; a gap without a user is not a change";
}

TEST(Evaluation, SamePersonIouOutsideZeroToOneIsRefused) {
  for (double bad : {0.0, -0.1, 1.5, std::numeric_limits<double>::quiet_NaN()}) {
    urgr::EvaluationOptions options;
    options.same_person_iou = bad;
    EXPECT_THROW(urgr::Evaluation{options}, urgr::Error) << bad;
  }
}

TEST(Evaluation, UnwritableReportFolderNamesIt) {
  try {
    urgr::writeReport("/proc/urgr_no_such_place/report", knownEvaluation(), {});
    FAIL() << "expected urgr::Error";
  } catch (const urgr::Error& e) {
    EXPECT_NE(std::string(e.what()).find("/proc/urgr_no_such_place"), std::string::npos) << e.what();
  }
}

// ------------------------------------------------------------------------------ behaviour replay

void appendFrames(std::vector<urgr::FrameOutcome>& frames, int count, Gesture truth, Gesture predicted,
                  double confidence) {
  urgr::FrameOutcome f = frame(truth, predicted, 10.0);
  f.confidence = confidence;
  frames.insert(frames.end(), static_cast<std::size_t>(count), f);
}

TEST(BehaviorReplay, ScoresWhatTheFilterLetsThroughAgainstTheLabels) {
  std::vector<urgr::FrameOutcome> frames;
  appendFrames(frames, 5, Gesture::None, Gesture::None, 0.9);      // NONE is stable: nothing moves
  appendFrames(frames, 6, Gesture::Stop, Gesture::Stop, 0.9);      // triggers on its 4th frame
  appendFrames(frames, 6, Gesture::None, Gesture::None, 0.9);
  appendFrames(frames, 4, Gesture::None, Gesture::ThumbsUp, 0.95);  // a false reading that lasts
  appendFrames(frames, 6, Gesture::ThumbsDown, Gesture::ThumbsUp, 0.9);  // the wrong gesture
  const urgr::BehaviorReplay r = urgr::replayBehavior(frames, urgr::RecognitionParams{});
  EXPECT_EQ(r.frames, 27);
  EXPECT_EQ(r.triggers, 2);  // stop, and the thumbs-up on NONE; it stays stable into the thumbs-down span
  EXPECT_EQ(r.right, 1);
  EXPECT_EQ(r.on_none, 1);
  EXPECT_EQ(r.wrong_gesture, 0);
  EXPECT_EQ(r.gesture_spans, 2);
  EXPECT_EQ(r.spans_with_right_trigger, 1);
  EXPECT_EQ(r.triggered[id(Gesture::Stop)][id(Gesture::Stop)], 1);
  EXPECT_EQ(r.triggered[id(Gesture::None)][id(Gesture::ThumbsUp)], 1);
  EXPECT_GE(r.triggered[id(Gesture::None)][id(Gesture::None)], 1);
}

TEST(BehaviorReplay, AnotherGestureIsWrongAndUnsureOrDroppedFramesNeverTrigger) {
  std::vector<urgr::FrameOutcome> frames;
  appendFrames(frames, 6, Gesture::ThumbsUp, Gesture::ThumbsDown, 0.9);
  appendFrames(frames, 6, Gesture::None, Gesture::None, 0.0);
  appendFrames(frames, 8, Gesture::Stop, Gesture::Stop, 0.79);  // under the 0.8 threshold
  appendFrames(frames, 3, Gesture::Stop, Gesture::Stop, 0.99);
  for (std::size_t i = frames.size() - 3; i < frames.size(); ++i) frames[i].dropped = true;
  urgr::FrameOutcome unseen = frame(Gesture::Stop, Gesture::Stop, 10.0, false);  // no user: NONE, confidence 0
  unseen.predicted = Gesture::Stop;  // whatever a frame without a user carries, it must not count
  unseen.confidence = 0.99;
  frames.insert(frames.end(), 4, unseen);
  const urgr::BehaviorReplay r = urgr::replayBehavior(frames, urgr::RecognitionParams{});
  EXPECT_EQ(r.frames, static_cast<long>(frames.size()) - 3);
  EXPECT_EQ(r.triggers, 1);
  EXPECT_EQ(r.wrong_gesture, 1);
  EXPECT_EQ(r.right, 0);
  EXPECT_EQ(r.on_none, 0);
  EXPECT_EQ(r.gesture_spans, 2);
  EXPECT_EQ(r.spans_with_right_trigger, 0);
}

// The onset rule replayed with the users' identities: the false read from the first look and the
// gesture of a user who appears making it do not act; a gesture its user was seen to begin does.
TEST(BehaviorReplay, WithRequireOnsetOnlyGesturesSeenToBeginAct) {
  std::vector<urgr::FrameOutcome> frames;
  const auto as = [&frames](int user, int count, Gesture truth, Gesture predicted) {
    appendFrames(frames, count, truth, predicted, 0.95);
    for (auto it = frames.end() - count; it != frames.end(); ++it) it->user_id = user;
  };
  as(0, 6, Gesture::None, Gesture::ThumbsUp);  // a still object read as thumbs-up from the first look
  as(0, 4, Gesture::None, Gesture::None);
  as(0, 6, Gesture::Stop, Gesture::Stop);      // begun: acts either way
  as(1, 6, Gesture::Beckoning, Gesture::Beckoning);  // someone new, already beckoning
  urgr::RecognitionParams onset;
  onset.require_onset = true;
  const urgr::BehaviorReplay plain = urgr::replayBehavior(frames, urgr::RecognitionParams{});
  EXPECT_EQ(plain.triggers, 3);
  EXPECT_EQ(plain.on_none, 1);
  const urgr::BehaviorReplay r = urgr::replayBehavior(frames, onset);
  EXPECT_EQ(r.triggers, 1);
  EXPECT_EQ(r.right, 1);
  EXPECT_EQ(r.on_none, 0);
  EXPECT_EQ(r.triggered[id(Gesture::Stop)][id(Gesture::Stop)], 1);
  EXPECT_EQ(r.spans_with_right_trigger, 1) << "of 2 spans";
}

TEST(BehaviorReplay, AnAnswerThatLandsJustAfterItsGestureEndedIsLateNotFalse) {
  std::vector<urgr::FrameOutcome> frames;
  appendFrames(frames, 2, Gesture::Beckoning, Gesture::None, 0.9);      // recognized late
  appendFrames(frames, 3, Gesture::Beckoning, Gesture::Beckoning, 0.9);
  appendFrames(frames, 2, Gesture::None, Gesture::Beckoning, 0.9);      // 4 of 5: fires after the span
  appendFrames(frames, 6, Gesture::None, Gesture::None, 0.9);
  appendFrames(frames, 4, Gesture::None, Gesture::Beckoning, 0.9);      // much later: an action on NONE
  const urgr::BehaviorReplay r = urgr::replayBehavior(frames, urgr::RecognitionParams{});
  EXPECT_EQ(r.triggers, 2);
  EXPECT_EQ(r.right, 1);
  EXPECT_EQ(r.on_none, 1);
  EXPECT_EQ(r.gesture_spans, 1);
  EXPECT_EQ(r.spans_with_right_trigger, 1);
}

}  // namespace
