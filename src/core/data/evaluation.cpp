#include "urgr/data/evaluation.hpp"

#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <iomanip>
#include <numeric>
#include <set>
#include <sstream>

#include "urgr/data/dataset.hpp"
#include "urgr/common/error.hpp"

namespace urgr {
namespace {

namespace fs = std::filesystem;
using nlohmann::json;

std::string formatNumber(double value) {
  std::ostringstream out;
  out << value;
  return out.str();
}

std::optional<double> ratio(long numerator, long denominator) {
  if (denominator == 0) return std::nullopt;
  return static_cast<double>(numerator) / static_cast<double>(denominator);
}

json optionalJson(const std::optional<double>& value) { return value ? json(*value) : json(nullptr); }

bool inBin(const DistanceBin& bin, double distance, bool closed_above) {
  return (distance >= bin.low && distance < bin.high) || (closed_above && distance == bin.high);
}

void finishBin(BinMetrics& bin) {
  bin.accuracy = ratio(bin.correct, bin.frames);
  bin.detection_rate = ratio(bin.detected, bin.frames);
}

void countInto(BinMetrics& bin, const FrameOutcome& frame) {
  if (frame.dropped) {
    ++bin.dropped;
    return;
  }
  ++bin.frames;
  bin.correct += frame.predicted == frame.truth;
  bin.detected += frame.user_found;
  ++bin.confusion[static_cast<std::size_t>(gestureId(frame.truth))][static_cast<std::size_t>(gestureId(frame.predicted))];
}

json confusionJson(const ConfusionMatrix& matrix) {
  json rows = json::array();
  for (const auto& row : matrix) rows.push_back(json(std::vector<long>(row.begin(), row.end())));
  return rows;
}

json binJson(const BinMetrics& bin) {
  return {{"bin", bin.bin.label()},    {"low_m", bin.bin.low},
          {"high_m", bin.bin.high},    {"frames", bin.frames},
          {"correct", bin.correct},    {"accuracy", optionalJson(bin.accuracy)},
          {"detected", bin.detected},  {"detection_rate", optionalJson(bin.detection_rate)},
          {"dropped", bin.dropped},    {"confusion", confusionJson(bin.confusion)}};
}

std::string csvNumber(const std::optional<double>& value) { return value ? formatNumber(*value) : ""; }

// Quotes a CSV field when it holds a separator, a quote or a line break.
std::string csvField(const std::string& text) {
  if (text.find_first_of(",\"\n\r") == std::string::npos) return text;
  std::string quoted = "\"";
  for (char c : text) quoted += c == '"' ? std::string("\"\"") : std::string(1, c);
  return quoted + "\"";
}

std::string classNamesHeader() {
  std::string header;
  for (auto g : kAllGestures) header += "," + std::string(gestureName(g));
  return header;
}

std::string percent(const std::optional<double>& value) {
  if (!value) return "-";
  std::ostringstream out;
  out << std::fixed << std::setprecision(1) << 100.0 * *value << "%";
  return out.str();
}

std::string milliseconds(double value) {
  std::ostringstream out;
  out << std::fixed << std::setprecision(2) << value;
  return out.str();
}

}  // namespace

std::string DistanceBin::label() const { return formatNumber(low) + "-" + formatNumber(high); }

std::vector<DistanceBin> defaultDistanceBins() {
  return {{2, 5}, {5, 10}, {10, 15}, {15, 20}, {20, 25}, {25, 28}};
}

std::vector<DistanceBin> parseDistanceBins(const std::string& text) {
  std::vector<DistanceBin> bins;
  std::stringstream items(text);
  std::string item;
  while (std::getline(items, item, ',')) {
    const auto bad = [&](const std::string& why) {
      return Error("distance bins \"" + text + "\": bin \"" + item + "\" " + why);
    };
    const auto dash = item.find('-', 1);  // from 1: a leading '-' would be a sign
    if (dash == std::string::npos) throw bad("is not LOW-HIGH (metres)");
    DistanceBin bin;
    std::size_t used_low = 0, used_high = 0;
    try {
      bin.low = std::stod(item.substr(0, dash), &used_low);
      bin.high = std::stod(item.substr(dash + 1), &used_high);
    } catch (const std::exception&) {
      throw bad("is not LOW-HIGH (metres)");
    }
    if (used_low != dash || used_high != item.size() - dash - 1) throw bad("is not LOW-HIGH (metres)");
    if (!(bin.low >= 0 && bin.low < bin.high)) throw bad("needs 0 <= LOW < HIGH");
    if (!bins.empty() && bin.low < bins.back().high) throw bad("overlaps or precedes the bin before it");
    bins.push_back(bin);
  }
  if (bins.empty()) throw Error("distance bins \"" + text + "\": no bin given (e.g. \"2-5,5-10\")");
  return bins;
}

double percentile(std::vector<double> values, double q) {
  if (values.empty()) throw Error("percentile of an empty list");
  std::sort(values.begin(), values.end());
  const double rank = std::clamp(q, 0.0, 1.0) * static_cast<double>(values.size() - 1);
  const auto below = static_cast<std::size_t>(std::floor(rank));
  const auto above = std::min(below + 1, values.size() - 1);
  return values[below] + (rank - static_cast<double>(below)) * (values[above] - values[below]);
}

Evaluation::Evaluation(EvaluationOptions options) : options_(std::move(options)) {
  if (options_.bins.empty()) throw Error("evaluation: no distance bins");
  if (options_.per_metre_max < 1 || options_.per_metre_max > 1000) {
    throw Error("evaluation: per_metre_max must be in [1, 1000], got " + std::to_string(options_.per_metre_max));
  }
  if (!(options_.same_person_iou > 0 && options_.same_person_iou <= 1)) {
    throw Error("evaluation: same_person_iou must be in (0, 1], got " + formatNumber(options_.same_person_iou));
  }
}

double boxIou(const cv::Rect2d& a, const cv::Rect2d& b) {
  if (a.empty() || b.empty()) return 0;
  const double overlap = (a & b).area();
  return overlap / (a.area() + b.area() - overlap);
}

UserIdentityRuns countUserIdentities(const std::vector<FrameOutcome>& frames) {
  UserIdentityRuns runs;
  std::set<int> seen;
  std::optional<int> last;
  for (const FrameOutcome& f : frames) {
    if (f.dropped || !f.user_found || f.user_id < 0) continue;
    ++runs.frames_with_user;
    seen.insert(f.user_id);
    if (last && *last != f.user_id) ++runs.changes;
    last = f.user_id;
  }
  runs.distinct = static_cast<long>(seen.size());
  return runs;
}

json toJson(const UserIdentityRuns& runs) {
  return {{"frames_with_user", runs.frames_with_user}, {"distinct", runs.distinct}, {"changes", runs.changes}};
}

void Evaluation::add(const FrameOutcome& outcome) { frames_.push_back(outcome); }

EvaluationSummary Evaluation::summarize() const {
  EvaluationSummary s;
  s.unlabelled = unlabelled_;
  const auto emptyBin = [](double low, double high) {
    BinMetrics bin;
    bin.bin = DistanceBin{low, high};
    return bin;
  };
  for (const auto& bin : options_.bins) s.per_bin.push_back(emptyBin(bin.low, bin.high));
  for (int metre = 0; metre < options_.per_metre_max; ++metre) s.per_metre.push_back(emptyBin(metre, metre + 1));
  std::map<std::string, std::vector<double>> latencies;

  for (const FrameOutcome& frame : frames_) {
    ++s.labelled;
    if (frame.dropped) {
      ++s.dropped;
    } else {
      ++s.processed;
      s.correct += frame.predicted == frame.truth;
      s.detected += frame.user_found;
      ++s.confusion[static_cast<std::size_t>(gestureId(frame.truth))][static_cast<std::size_t>(gestureId(frame.predicted))];
      for (const auto& [stage, ms] : frame.stage_ms) latencies[stage].push_back(ms);
      if (frame.true_box && frame.user_box) {
        UserIdentityStats& u = s.user_identity;
        ++u.checked;
        if (boxIou(*frame.true_box, *frame.user_box) >= options_.same_person_iou) {
          ++u.labelled_person;
        } else {
          ++u.other_person;
          u.correct_as_other += frame.predicted == frame.truth;
          u.passed_over += std::any_of(frame.person_boxes.begin(), frame.person_boxes.end(), [&](const cv::Rect2d& box) {
            return boxIou(*frame.true_box, box) >= options_.same_person_iou;
          });
        }
      }
    }
    if (!std::isfinite(frame.true_distance_m)) {
      s.without_distance += !frame.dropped;
      continue;
    }
    bool binned = false;
    for (std::size_t i = 0; i < s.per_bin.size(); ++i) {
      if (inBin(s.per_bin[i].bin, frame.true_distance_m, i + 1 == s.per_bin.size())) {
        countInto(s.per_bin[i], frame);
        binned = true;
        break;
      }
    }
    s.outside_bins += !binned && !frame.dropped;
    const double metre = std::floor(frame.true_distance_m);
    if (metre >= 0 && metre < options_.per_metre_max) countInto(s.per_metre[static_cast<std::size_t>(metre)], frame);
  }

  s.accuracy = ratio(s.correct, s.processed);
  s.detection_rate = ratio(s.detected, s.processed);
  s.drop_rate = ratio(s.dropped, s.labelled);
  s.user_identity.labelled_rate = ratio(s.user_identity.labelled_person, s.user_identity.checked);
  double f1_sum = 0;
  int f1_count = 0;
  for (std::size_t c = 0; c < kGestureCount; ++c) {
    ClassMetrics& m = s.per_class[c];
    m.true_positives = s.confusion[c][c];
    for (std::size_t other = 0; other < kGestureCount; ++other) {
      m.support += s.confusion[c][other];
      m.predicted += s.confusion[other][c];
    }
    m.precision = ratio(m.true_positives, m.predicted);
    m.recall = ratio(m.true_positives, m.support);
    if (m.precision && m.recall) {
      m.f1 = *m.precision + *m.recall > 0 ? 2 * *m.precision * *m.recall / (*m.precision + *m.recall) : 0.0;
      f1_sum += *m.f1;
      ++f1_count;
    }
  }
  if (f1_count > 0) s.macro_f1 = f1_sum / f1_count;
  for (auto& bin : s.per_bin) finishBin(bin);
  for (auto& bin : s.per_metre) finishBin(bin);
  for (const auto& [stage, values] : latencies) {
    LatencyStats stats;
    stats.count = static_cast<long>(values.size());
    stats.median = percentile(values, 0.5);
    stats.p95 = percentile(values, 0.95);
    stats.mean = std::accumulate(values.begin(), values.end(), 0.0) / static_cast<double>(values.size());
    stats.max = *std::max_element(values.begin(), values.end());
    s.latency_ms[stage] = stats;
  }
  return s;
}

json summaryToJson(const EvaluationSummary& s, const json& context) {
  json classes = json::array();
  for (auto g : kAllGestures) classes.push_back(std::string(gestureName(g)));
  json per_class = json::object();
  for (auto g : kAllGestures) {
    const ClassMetrics& m = s.per_class[static_cast<std::size_t>(gestureId(g))];
    per_class[std::string(gestureName(g))] = {
        {"support", m.support}, {"predicted", m.predicted}, {"true_positives", m.true_positives},
        {"precision", optionalJson(m.precision)}, {"recall", optionalJson(m.recall)}, {"f1", optionalJson(m.f1)}};
  }
  json per_bin = json::array();
  for (const auto& bin : s.per_bin) per_bin.push_back(binJson(bin));
  json per_metre = json::array();
  for (const auto& bin : s.per_metre) per_metre.push_back(binJson(bin));
  json latency = json::object();
  for (const auto& [stage, stats] : s.latency_ms) {
    latency[stage] = {{"count", stats.count}, {"median", stats.median}, {"p95", stats.p95},
                      {"mean", stats.mean}, {"max", stats.max}};
  }
  return {{"format", "urgr-eval-report"},
          {"version", 1},
          {"run", context},
          {"classes", classes},
          {"frames",
           {{"labelled", s.labelled}, {"processed", s.processed}, {"dropped", s.dropped},
            {"unlabelled", s.unlabelled}, {"without_distance", s.without_distance},
            {"outside_bins", s.outside_bins}}},
          {"accuracy", optionalJson(s.accuracy)},
          {"correct", s.correct},
          {"detection_rate", optionalJson(s.detection_rate)},
          {"detected", s.detected},
          {"drop_rate", optionalJson(s.drop_rate)},
          {"macro_f1", optionalJson(s.macro_f1)},
          {"confusion", confusionJson(s.confusion)},
          {"per_class", per_class},
          {"per_bin", per_bin},
          {"per_metre", per_metre},
          {"latency_ms", latency},
          {"user_identity",
           {{"checked", s.user_identity.checked},
            {"labelled_person", s.user_identity.labelled_person},
            {"other_person", s.user_identity.other_person},
            {"correct_as_other", s.user_identity.correct_as_other},
            {"passed_over", s.user_identity.passed_over},
            {"labelled_rate", optionalJson(s.user_identity.labelled_rate)}}}};
}

std::string summaryMarkdown(const EvaluationSummary& s, const json& context) {
  std::ostringstream md;
  md << "# urgr evaluation\n\n";
  if (context.contains("input")) md << "Input: `" << context["input"].get<std::string>() << "`";
  if (context.contains("mode")) md << " (" << context["mode"].get<std::string>() << ")";
  md << "\n\n";
  md << "- Frames: " << s.labelled << " labelled, " << s.processed << " processed, " << s.dropped
     << " dropped, " << s.unlabelled << " without a label (not scored)\n";
  md << "- Accuracy: **" << percent(s.accuracy) << "** (" << s.correct << "/" << s.processed << ")";
  md << ", macro F1 " << (s.macro_f1 ? formatNumber(std::round(*s.macro_f1 * 1000) / 1000) : std::string("-")) << "\n";
  md << "- Detection rate: " << percent(s.detection_rate) << " (" << s.detected << "/" << s.processed << ")\n";
  if (s.dropped > 0) md << "- Dropped (no result): " << percent(s.drop_rate) << "\n";
  if (s.user_identity.checked > 0) {
    const UserIdentityStats& u = s.user_identity;
    md << "- User: the labelled person in " << percent(u.labelled_rate) << " (" << u.labelled_person << "/"
       << u.checked << ") of the frames with a labelled box and a user; another person in " << u.other_person
       << " (" << u.correct_as_other << " of them scored right all the same; in " << u.passed_over
       << " the labelled person was found too and not chosen)\n";
  }
  if (s.without_distance > 0 || s.outside_bins > 0) {
    md << "- Not in the distance table: " << s.without_distance << " without distance, " << s.outside_bins
       << " outside the bins\n";
  }
  md << "\n| distance (m) | frames | accuracy | detection rate | dropped |\n|---|---|---|---|---|\n";
  for (const auto& bin : s.per_bin) {
    md << "| " << bin.bin.label() << " | " << bin.frames << " | " << percent(bin.accuracy) << " | "
       << percent(bin.detection_rate) << " | " << bin.dropped << " |\n";
  }
  md << "\n| class | support | precision | recall | F1 |\n|---|---|---|---|---|\n";
  for (auto g : kAllGestures) {
    const ClassMetrics& m = s.per_class[static_cast<std::size_t>(gestureId(g))];
    md << "| " << gestureName(g) << " | " << m.support << " | " << percent(m.precision) << " | "
       << percent(m.recall) << " | " << percent(m.f1) << " |\n";
  }
  md << "\nConfusion matrix, all distances (rows: true, columns: predicted)\n\n|" ;
  for (auto g : kAllGestures) md << " | " << gestureName(g);
  md << " |\n|---";
  for (std::size_t i = 0; i < kGestureCount; ++i) md << "|---";
  md << "|\n";
  for (auto g : kAllGestures) {
    md << "| " << gestureName(g);
    for (long count : s.confusion[static_cast<std::size_t>(gestureId(g))]) md << " | " << count;
    md << " |\n";
  }
  if (!s.latency_ms.empty()) {
    md << "\n| stage | frames | median ms | p95 ms |\n|---|---|---|---|\n";
    for (const auto& [stage, stats] : s.latency_ms) {
      md << "| " << stage << " | " << stats.count << " | " << milliseconds(stats.median) << " | "
         << milliseconds(stats.p95) << " |\n";
    }
  }
  return md.str();
}

void writeReport(const std::string& folder, const Evaluation& evaluation, const json& context) {
  std::error_code error;
  fs::create_directories(folder, error);
  if (error) throw Error("report folder " + folder + ": " + error.message());
  const EvaluationSummary s = evaluation.summarize();
  const auto write = [&](const char* name, const std::string& text) {
    writeFileAtomically((fs::path(folder) / name).string(), text);
  };
  write("report.json", summaryToJson(s, context).dump(2) + "\n");
  write("summary.md", summaryMarkdown(s, context));

  std::ostringstream frames;
  frames << "id,true_gesture,predicted_gesture,correct,confidence,true_distance_m,estimated_distance_m,arm,"
            "dropped,user_found,classified,enhanced,detect_ms,crop_ms,enhance_ms,classify_ms,total_ms,convert_ms,"
            "user_box_iou,user_id\n";
  const auto stage = [](const FrameOutcome& f, const char* name) {
    const auto it = f.stage_ms.find(name);
    return it == f.stage_ms.end() ? std::string() : formatNumber(it->second);
  };
  const auto finite = [](double v) { return std::isfinite(v) ? formatNumber(v) : std::string(); };
  for (const FrameOutcome& f : evaluation.frames()) {
    frames << csvField(f.id) << "," << gestureName(f.truth) << ","
           << (f.dropped ? std::string() : std::string(gestureName(f.predicted))) << ","
           << (f.dropped ? "" : f.predicted == f.truth ? "1" : "0") << "," << (f.dropped ? "" : formatNumber(f.confidence))
           << "," << finite(f.true_distance_m) << "," << finite(f.estimated_distance_m) << "," << csvField(f.arm) << ","
           << f.dropped << "," << f.user_found << "," << f.classified << "," << f.enhanced << ","
           << stage(f, "detect") << "," << stage(f, "crop") << "," << stage(f, "enhance") << ","
           << stage(f, "classify") << "," << stage(f, "total") << "," << stage(f, "convert") << ","
           << (f.true_box && f.user_box ? formatNumber(boxIou(*f.true_box, *f.user_box)) : std::string()) << ","
           << (f.dropped || f.user_id < 0 ? std::string() : std::to_string(f.user_id)) << "\n";
  }
  write("frames.csv", frames.str());

  const auto binsCsv = [](const std::vector<BinMetrics>& bins) {
    std::ostringstream out;
    out << "bin,low_m,high_m,frames,correct,accuracy,detected,detection_rate,dropped\n";
    for (const auto& b : bins) {
      out << b.bin.label() << "," << b.bin.low << "," << b.bin.high << "," << b.frames << "," << b.correct << ","
          << csvNumber(b.accuracy) << "," << b.detected << "," << csvNumber(b.detection_rate) << "," << b.dropped << "\n";
    }
    return out.str();
  };
  write("per_bin.csv", binsCsv(s.per_bin));
  write("per_metre.csv", binsCsv(s.per_metre));

  std::ostringstream per_class;
  per_class << "class,support,predicted,true_positives,precision,recall,f1\n";
  for (auto g : kAllGestures) {
    const ClassMetrics& m = s.per_class[static_cast<std::size_t>(gestureId(g))];
    per_class << gestureName(g) << "," << m.support << "," << m.predicted << "," << m.true_positives << ","
              << csvNumber(m.precision) << "," << csvNumber(m.recall) << "," << csvNumber(m.f1) << "\n";
  }
  write("per_class.csv", per_class.str());

  const auto matrixRows = [](std::ostringstream& out, const std::string& prefix, const ConfusionMatrix& m) {
    for (auto g : kAllGestures) {
      out << prefix << gestureName(g);
      for (long count : m[static_cast<std::size_t>(gestureId(g))]) out << "," << count;
      out << "\n";
    }
  };
  std::ostringstream confusion;
  confusion << "true\\predicted" << classNamesHeader() << "\n";
  matrixRows(confusion, "", s.confusion);
  write("confusion.csv", confusion.str());
  std::ostringstream confusion_bins;
  confusion_bins << "bin,true\\predicted" << classNamesHeader() << "\n";
  for (const auto& b : s.per_bin) matrixRows(confusion_bins, b.bin.label() + ",", b.confusion);
  write("confusion_per_bin.csv", confusion_bins.str());

  std::ostringstream latency;
  latency << "stage,frames,median_ms,p95_ms,mean_ms,max_ms\n";
  for (const auto& [name, st] : s.latency_ms) {
    latency << name << "," << st.count << "," << st.median << "," << st.p95 << "," << st.mean << "," << st.max << "\n";
  }
  write("latency.csv", latency.str());
}

std::string plotReport(const std::string& folder, const std::string& script) {
  if (!fs::exists(script)) return "no " + script;
  const pid_t pid = ::fork();
  if (pid == 0) {
    ::execl("/usr/bin/python3", "/usr/bin/python3", script.c_str(), folder.c_str(), static_cast<char*>(nullptr));
    ::_exit(127);
  }
  int status = 0;
  if (pid < 0 || ::waitpid(pid, &status, 0) < 0) return "cannot run /usr/bin/python3 " + script;
  const int code = WIFEXITED(status) ? WEXITSTATUS(status) : -1;
  if (code == 0) return "";
  if (code == 3) return "matplotlib is missing for /usr/bin/python3 (apt install python3-matplotlib)";
  if (code == 127) return "cannot run /usr/bin/python3 " + script;
  return script + " failed (exit " + std::to_string(code) + ")";
}

}  // namespace urgr
