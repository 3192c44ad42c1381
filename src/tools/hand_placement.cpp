// urgr_hand_placement: where the hand stage's crop lands, placed by the hand locator (its heat map's
// peak) or by the body pose (past the gesturing arm's wrist), against the labelled hand of a dataset
// (training/synth's hand_box). At the labelled person boxes, per distance bin: the share of gesture
// records whose hand square contains the labelled hand's centre, and the median centre error over
// the hand square's side; and how often the pose's gesturing arm is the labelled one. With --detector,
// end to end: the boxes come from the shipped detector's search of each still frame (as urgr_image's),
// and a record whose person it misses is a miss for both placements. Prints a table and one JSON line
// (--out-json writes it to a file). With --prior-gain / --prior-sigma it also places the hand at the
// locator's peak with the pose's hands as a prior (hand_stage.hpp HandPrior; the recognizer's
// hand_pose_prior_gain / _sigma), each combination of the lists a column of its own: the measurement
// those parameters are chosen by.
//
//   urgr_hand_placement --dataset DIR [--models DIR] [--detector] [--limit N] [--prior-gain G,..]
//                       [--prior-sigma S,..] [--prior-idle-weight W] [--out-json FILE] [--out-records FILE]
#include <algorithm>
#include <cmath>
#include <fstream>
#include <iomanip>
#include <iostream>
#include <map>
#include <optional>
#include <sstream>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>
#include <opencv2/imgcodecs.hpp>

#include "command_line.hpp"
#include "urgr/perception/crop.hpp"
#include "urgr/data/dataset.hpp"
#include "urgr/common/error.hpp"
#include "urgr/perception/hand_stage.hpp"
#include "urgr/perception/model_manifest.hpp"
#include "urgr/perception/pose_estimator.hpp"
#include "urgr/perception/person_finder.hpp"
#include "urgr/perception/pose_reading.hpp"
#include "urgr/perception/recognizer.hpp"

namespace {

using nlohmann::json;

void usage(std::ostream& out) {
  out << "usage: urgr_hand_placement --dataset DIR [--models DIR] [--detector] [--limit N] [--out-json FILE]\n"
         "                            [--out-records FILE]\n"
         "  --dataset DIR   a dataset folder whose labels carry person_box and hand_box (training/synth)\n"
         "  --models DIR    models folder (default: " URGR_MODELS_DIR "): its recognizer.json's hand stage and pose net\n"
         "  --detector      end to end: the person boxes from the models' detector (a full search of each still\n"
         "                  frame: 9 tiles, as urgr_image), matched to the labelled box (IoU >= 0.3); a missed\n"
         "                  person is a miss for both placements (default: the labelled boxes)\n"
         "  --limit N       read at most N gesture records (default: all)\n"
         "  --prior-gain G,..  the pose prior's gains to measure (the recognizer's hand_pose_prior_gain; default:\n"
         "                  its default)\n"
         "  --prior-sigma S,.. the pose prior's widths over the box height (hand_pose_prior_sigma; default: its default)\n"
         "  --prior-idle-weight W  the weight of a hanging arm's hand (hand_pose_prior_idle_weight; default: its default)\n"
         "  --out-json F    also write the result as JSON to F\n"
         "  --out-records F one JSON line per record read (image, gesture, labelled and pose arm, hits)\n";
}

struct Tally {
  int records = 0, locator_hits = 0, pose_hits = 0, combined_hits = 0, pose_found = 0, person_missed = 0;
  std::vector<int> prior_hits;  // per (gain, sigma) combination of the pose prior
  int arm_labelled = 0, arm_agrees = 0;  // records with a labelled arm where the pose found one; agreeing
  std::vector<double> locator_error, pose_error;  // centre distance over the hand square's side

  static double median(std::vector<double> v) {
    if (v.empty()) return std::nan("");
    std::nth_element(v.begin(), v.begin() + static_cast<std::ptrdiff_t>(v.size() / 2), v.end());
    return v[v.size() / 2];
  }
  json toJson() const {
    const auto share = [this](int n) { return records ? static_cast<double>(n) / records : std::nan(""); };
    return {{"records", records}, {"locator_hit_rate", share(locator_hits)}, {"pose_hit_rate", share(pose_hits)},
            {"pose_or_locator_hit_rate", share(combined_hits)}, {"pose_arm_found", share(pose_found)},
            {"person_missed", share(person_missed)},
            {"locator_median_error", median(locator_error)}, {"pose_median_error", median(pose_error)},
            {"arm_compared", arm_labelled},
            {"arm_agreement", arm_labelled ? static_cast<double>(arm_agrees) / arm_labelled : std::nan("")}};
  }
  double priorRate(std::size_t k) const {
    return records && k < prior_hits.size() ? static_cast<double>(prior_hits[k]) / records : std::nan("");
  }
};

bool contains(const cv::Rect& region, const cv::Point2d& point) {
  return point.x >= region.x && point.x < region.x + region.width && point.y >= region.y &&
         point.y < region.y + region.height;
}

double errorOver(const cv::Rect& region, const cv::Point2d& point) {
  const cv::Point2d centre(region.x + region.width / 2.0, region.y + region.height / 2.0);
  return cv::norm(centre - point) / std::max(1, region.width);
}

std::vector<double> numberList(const std::string& flag, const std::string& text) {
  std::vector<double> out;
  std::stringstream in(text);
  std::string item;
  while (std::getline(in, item, ',')) {
    std::size_t used = 0;
    double value = 0;
    try {
      value = std::stod(item, &used);
    } catch (const std::exception&) {
      used = 0;
    }
    if (used != item.size() || !std::isfinite(value) || value < 0) {
      throw urgr::Error(flag + " takes comma-separated numbers >= 0, got \"" + text + "\"");
    }
    out.push_back(value);
  }
  if (out.empty()) throw urgr::Error(flag + " takes comma-separated numbers >= 0, got \"" + text + "\"");
  return out;
}

}  // namespace

int main(int argc, char** argv) {
  std::string dataset_dir, models_dir = URGR_MODELS_DIR, out_json, out_records, prior_gains, prior_sigmas, idle_weight_arg;
  int limit = 0;
  bool end_to_end = false;
  urgr::tools::CommandLine args("urgr_hand_placement", argc, argv, usage);
  while (args.next()) {
    const std::string& arg = args.arg();
    if (arg == "-h" || arg == "--help") {
      usage(std::cout);
      return 0;
    } else if (arg == "--dataset") {
      dataset_dir = args.value();
    } else if (arg == "--models") {
      models_dir = args.value();
    } else if (arg == "--detector") {
      end_to_end = true;
    } else if (arg == "--limit") {
      limit = args.integer(1, 10000000);
    } else if (arg == "--prior-gain") {
      prior_gains = args.value();
    } else if (arg == "--prior-sigma") {
      prior_sigmas = args.value();
    } else if (arg == "--prior-idle-weight") {
      idle_weight_arg = args.value();
    } else if (arg == "--out-json") {
      out_json = args.value();
    } else if (arg == "--out-records") {
      out_records = args.value();
    } else {
      args.unknown();
    }
  }
  if (dataset_dir.empty()) {
    usage(std::cerr);
    return 2;
  }
  try {
    const urgr::ModelSelection models = urgr::selectModels(models_dir, {});
    if (models.hand_locator_model.empty() || models.pose_model.empty()) {
      throw urgr::Error(models_dir + " has no hand stage or no pose net to compare");
    }
    const urgr::RecognizerConfig defaults;
    const std::vector<double> gains =
        prior_gains.empty() ? std::vector<double>{defaults.hand_pose_prior_gain} : numberList("--prior-gain", prior_gains);
    const std::vector<double> sigmas = prior_sigmas.empty() ? std::vector<double>{defaults.hand_pose_prior_sigma}
                                                            : numberList("--prior-sigma", prior_sigmas);
    const double idle_weight = idle_weight_arg.empty() ? defaults.hand_pose_prior_idle_weight
                                                       : numberList("--prior-idle-weight", idle_weight_arg).front();
    std::vector<std::pair<double, double>> priors;  // (gain, sigma)
    for (double g : gains) {
      for (double sg : sigmas) {
        if (!(sg > 0)) throw urgr::Error("--prior-sigma must be > 0");
        priors.emplace_back(g, sg);
      }
    }
    urgr::HandStage hand(models.hand_locator_model, models.hand_classifier_model);
    urgr::PoseEstimator pose(models.pose_model);
    std::unique_ptr<urgr::Recognizer> search;  // --detector: the person search alone
    if (end_to_end) {
      if (models.detector_model.empty()) throw urgr::Error(models_dir + " has no person detector for --detector");
      urgr::RecognizerConfig config;
      config.detector_model = models.detector_model;
      config.finder.tiles_per_frame = 9;
      search = std::make_unique<urgr::Recognizer>(config);
    }
    const double a = hand.locator().sidecar().crop_a.value_or(urgr::kDefaultCropRatio);
    const urgr::Dataset dataset = urgr::Dataset::read(dataset_dir);
    const std::vector<std::pair<double, std::string>> bins = {{5, "2-5"},   {10, "5-10"},  {15, "10-15"},
                                                              {20, "15-20"}, {25, "20-25"}, {1e9, "25-28"}};
    std::map<std::string, Tally> per_bin;
    std::ofstream records_out;
    if (!out_records.empty()) {
      records_out.open(out_records);
      if (!records_out) throw urgr::Error(out_records + ": cannot be written");
    }
    Tally all;
    for (const urgr::DatasetRecord& record : dataset.records) {
      if (limit && all.records >= limit) break;
      if (record.gesture == urgr::Gesture::None || !record.person_box || !record.extra.contains("hand_box") ||
          !record.extra["hand_box"].is_array()) {
        continue;
      }
      const auto hb = record.extra["hand_box"].get<std::vector<double>>();
      if (hb.size() != 4) continue;
      const cv::Point2d hand_centre(hb[0] + hb[2] / 2, hb[1] + hb[3] / 2);
      const cv::Mat bgr = cv::imread(dataset.pathOf(record.image), cv::IMREAD_COLOR);
      if (bgr.empty()) throw urgr::Error(dataset.pathOf(record.image) + ": cannot read the image");
      std::string bin = bins.back().second;
      for (const auto& [upper, name] : bins) {
        if (record.distance_m < upper) {
          bin = name;
          break;
        }
      }
      cv::Rect2f box(*record.person_box);
      if (search) {
        search->reset();
        const urgr::FoundPeople found = search->search(bgr);
        double best = 0.3;
        bool matched = false;
        for (const urgr::TrackedPerson& person : found.persons) {
          const double overlap = urgr::boxIou(person.box, cv::Rect2f(*record.person_box));
          if (overlap >= best) {
            best = overlap;
            box = person.box;
            matched = true;
          }
        }
        if (!matched) {
          for (Tally* t : {&all, &per_bin[bin]}) {
            ++t->records;
            ++t->person_missed;
            t->prior_hits.resize(priors.size());
          }
          if (records_out) {
            records_out << json{{"image", record.image}, {"gesture", std::string(urgr::gestureName(record.gesture))},
                                {"distance_m", record.distance_m}, {"person_missed", true}}
                               .dump()
                        << "\n";
          }
          continue;
        }
      }
      const cv::Rect region = urgr::cropRegion(box, bgr.size(), a);
      const cv::Mat crop = urgr::cropUser(bgr, box, hand.locator().inputSize(), a);
      const urgr::FramePart part = hand.keepFramePart(bgr, region, box.height);
      const urgr::LocatedHand located = hand.locateHand(crop, region, box.height, part);
      const urgr::Pose body = pose.estimate(bgr, box);
      const auto arm = urgr::gesturingArm(body);
      std::vector<bool> prior_hit;
      urgr::HandPrior prior = urgr::handPriorFromPose(body, 0, 0.1, idle_weight);  // the hands, once
      for (const auto& [gain, sigma] : priors) {
        prior.gain = gain;
        prior.sigma_over_box_height = sigma;
        const cv::Point2d peak = hand.priorPeak(located.location, region, box.height, prior).first;
        prior_hit.push_back(contains(hand.handRegionAt(peak, box.height), hand_centre));
      }
      // The square the hand stage would read with hand_from_pose: the same rule around the pose's hand.
      const std::optional<cv::Rect> pose_region =
          arm ? std::optional<cv::Rect>(hand.handRegionAt(arm->hand, box.height)) : std::nullopt;
      if (records_out) {
        records_out << json{{"image", record.image}, {"gesture", std::string(urgr::gestureName(record.gesture))},
                            {"distance_m", record.distance_m}, {"arm", record.arm},
                            {"pose_arm", arm ? json(arm->side) : json(nullptr)},
                            {"pose_activity", arm ? json(arm->activity) : json(nullptr)},
                            {"pose_score", arm ? json(arm->score) : json(nullptr)},
                            {"locator_hit", contains(located.region, hand_centre)},
                            {"prior_hits", prior_hit},
                            {"pose_hit", pose_region ? json(contains(*pose_region, hand_centre)) : json(nullptr)}}
                           .dump()
                    << "\n";
      }
      for (Tally* t : {&all, &per_bin[bin]}) {
        ++t->records;
        t->prior_hits.resize(priors.size());
        for (std::size_t k = 0; k < priors.size(); ++k) t->prior_hits[k] += prior_hit[k];
        const bool locator_hit = contains(located.region, hand_centre);
        t->locator_hits += locator_hit;
        t->locator_error.push_back(errorOver(located.region, hand_centre));
        if (pose_region) {
          ++t->pose_found;
          if (!record.arm.empty()) {
            ++t->arm_labelled;
            t->arm_agrees += arm->side == record.arm;
          }
          const bool pose_hit = contains(*pose_region, hand_centre);
          t->pose_hits += pose_hit;
          t->combined_hits += pose_hit;
          t->pose_error.push_back(errorOver(*pose_region, hand_centre));
        } else {
          t->combined_hits += locator_hit;
        }
      }
    }
    if (all.records == 0) throw urgr::Error(dataset_dir + ": no gesture record with person_box and hand_box");
    json out = {{"dataset", dataset_dir}, {"boxes", end_to_end ? "detector" : "labelled"}, {"all", all.toJson()},
                {"bins", json::object()}};
    std::cout << "bin     records  locator  pose(arm found)  pose-or-locator  arm found  person missed  median err loc / pose\n";
    for (const auto& [upper, name] : bins) {
      if (!per_bin.count(name)) continue;
      const json t = per_bin[name].toJson();
      out["bins"][name] = t;
      std::cout << std::left << std::setw(8) << name << std::right << std::setw(7) << t["records"].get<int>()
                << std::fixed << std::setprecision(1) << std::setw(9) << 100 * t["locator_hit_rate"].get<double>()
                << std::setw(17) << 100 * t["pose_hit_rate"].get<double>() << std::setw(17)
                << 100 * t["pose_or_locator_hit_rate"].get<double>() << std::setw(11)
                << 100 * t["pose_arm_found"].get<double>() << std::setw(15) << 100 * t["person_missed"].get<double>()
                << std::setprecision(2) << std::setw(12)
                << t["locator_median_error"].get<double>() << " / " << t["pose_median_error"].get<double>() << "\n";
    }
    const json t = all.toJson();
    std::cout << "all     " << std::setw(7) << all.records << std::setprecision(1) << std::setw(9)
              << 100 * t["locator_hit_rate"].get<double>() << std::setw(17) << 100 * t["pose_hit_rate"].get<double>()
              << std::setw(17) << 100 * t["pose_or_locator_hit_rate"].get<double>() << std::setw(11)
              << 100 * t["pose_arm_found"].get<double>() << std::setw(15) << 100 * t["person_missed"].get<double>()
              << "\n"
              << "the pose's gesturing arm agrees with the labelled arm on " << std::setprecision(1)
              << 100 * t["arm_agreement"].get<double>() << " % of the " << t["arm_compared"].get<int>()
              << " records where it found one\n"
              << "(hit: the hand square contains the labelled hand's centre; pose: records where the pose found a\n"
                 " gesturing arm, the rest count as misses; pose-or-locator: the pose where it found an arm, else the locator;\n"
                 " person missed: --detector found no box on the labelled person, a miss for every placement)\n";
    out["priors"] = json::array();
    std::cout << "\nthe locator with the pose's hands as a prior (hand_pose_prior_gain / _sigma), hit rate %:\n"
              << "gain   sigma ";
    for (const auto& [upper, name] : bins) {
      if (per_bin.count(name)) std::cout << std::setw(8) << name;
    }
    std::cout << "     all\n";
    for (std::size_t k = 0; k < priors.size(); ++k) {
      json row = {{"gain", priors[k].first}, {"sigma", priors[k].second}, {"all", all.priorRate(k)}, {"bins", json::object()}};
      std::cout << std::left << std::setw(7) << std::setprecision(2) << priors[k].first << std::setw(6)
                << priors[k].second << std::right << std::setprecision(1);
      for (const auto& [upper, name] : bins) {
        if (!per_bin.count(name)) continue;
        row["bins"][name] = per_bin[name].priorRate(k);
        std::cout << std::setw(8) << 100 * per_bin[name].priorRate(k);
      }
      std::cout << std::setw(8) << 100 * all.priorRate(k) << "\n";
      out["priors"].push_back(row);
    }
    std::cout << "(gain 0: the locator alone)\n";
    std::cout << out.dump() << std::endl;
    if (!out_json.empty()) std::ofstream(out_json) << out.dump(2) << "\n";
  } catch (const std::exception& e) {
    std::cerr << "urgr_hand_placement: " << e.what() << "\n";
    return 1;
  }
  return 0;
}
