// urgr_detector_eval: person recall of the plain full-frame pass and of the small-person strategy
// (PersonFinder), per distance bin, on a dataset folder (labels.jsonl with person_box + distance_m;
// several lines may name the same image, one per labelled person).
//
//   urgr_detector_eval --dataset DIR [--model F] [--frames 8] [--input-size N] [--threads 2]
//                      [--bin-m 1] [--iou 0.5] [--window-scale S] [--min-window PX] [--window-threshold T]
//                      [--tiles-per-frame N] [--tile-grid N] [--verbose]
// The strategy sees each image as a still sequence of --frames frames (a user standing to gesture);
// a person counts as found by it when a box with IoU >= --iou covers them in any of the last 4
// frames (one full-frame period), and "user" when the finder's user box covers them in the last.
#include <algorithm>
#include <chrono>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <iomanip>
#include <iostream>
#include <map>

#include <nlohmann/json.hpp>
#include <opencv2/core/utility.hpp>
#include <opencv2/imgcodecs.hpp>

#include "command_line.hpp"
#include "urgr/common/error.hpp"
#include "urgr/perception/person_detector.hpp"
#include "urgr/perception/person_finder.hpp"

namespace {

namespace fs = std::filesystem;

struct Labelled {
  cv::Rect2f box;
  double distance_m;
};

struct Bin {
  int n = 0, plain = 0, strategy = 0, user = 0;
  double height_px = 0, passes = 0;
};

double iou(const cv::Rect2f& a, const cv::Rect2f& b) {
  const double inter = (a & b).area();
  return inter / (a.area() + b.area() - inter);
}

bool covered(const cv::Rect2f& truth, const std::vector<cv::Rect2f>& boxes, double threshold) {
  return std::any_of(boxes.begin(), boxes.end(), [&](const cv::Rect2f& b) { return iou(b, truth) >= threshold; });
}

void usage(std::ostream& out) {
  out << "usage: urgr_detector_eval --dataset DIR [--model F] [--frames 8] [--input-size N] [--threads 2]\n"
               "                          [--bin-m 1] [--iou 0.5] [--window-scale S] [--min-window PX] [--window-threshold T]\n"
               "                          [--tiles-per-frame N] [--tile-grid N] [--verbose]\n";
}

}  // namespace

int main(int argc, char** argv) {
  std::string dataset, model = URGR_MODELS_DIR "/person_detector.onnx";
  int frames = 8, input_size = 0, threads = 2;
  double bin_m = 1, iou_threshold = 0.5;
  bool verbose = false;
  urgr::PersonFinderOptions finder_options;
  urgr::tools::CommandLine args("urgr_detector_eval", argc, argv, usage);
  while (args.next()) {
    const std::string& arg = args.arg();
    if (arg == "-h" || arg == "--help") {
      usage(std::cout);
      return 0;
    } else if (arg == "--dataset") dataset = args.value();
    else if (arg == "--model") model = args.value();
    else if (arg == "--frames") frames = args.integer(4, 1000000);
    else if (arg == "--input-size") input_size = args.integer(0, 4096);
    else if (arg == "--threads") threads = args.integer(0, 64);
    else if (arg == "--bin-m") bin_m = args.number(0.01, 100);
    else if (arg == "--iou") iou_threshold = args.number(0, 1);
    else if (arg == "--window-scale") finder_options.window_scale = args.number(0, 1000);
    else if (arg == "--min-window") finder_options.min_window_height = args.integer(0, 100000);
    else if (arg == "--window-threshold") finder_options.window_score_threshold = static_cast<float>(args.number(0, 1));
    else if (arg == "--tiles-per-frame") finder_options.tiles_per_frame = args.integer(0, 1000);
    else if (arg == "--tile-grid") finder_options.tile_rows = finder_options.tile_cols = args.integer(1, 100);
    else if (arg == "--verbose") verbose = true;
    else args.unknown();
  }
  if (dataset.empty()) args.fail("--dataset is required");

  try {
    cv::setNumThreads(threads);
    std::map<std::string, std::vector<Labelled>> images;  // ordered: reproducible runs
    std::ifstream labels(fs::path(dataset) / "labels.jsonl");
    if (!labels) throw urgr::Error("dataset " + dataset + ": no labels.jsonl");
    std::string line;
    while (std::getline(labels, line)) {
      if (line.empty()) continue;
      const auto doc = nlohmann::json::parse(line);
      const auto& b = doc.at("person_box");
      images[doc.at("image").get<std::string>()].push_back(
          {cv::Rect2f(b[0].get<float>(), b[1].get<float>(), b[2].get<float>(), b[3].get<float>()),
           doc.value("distance_m", std::nan(""))});
    }

    urgr::PersonDetectorOptions options;
    options.input_size = input_size;
    urgr::PersonDetector detector(model, options);
    std::map<long, Bin> bins;
    double plain_ms = 0, strategy_ms = 0;
    int strategy_frames = 0;
    for (const auto& [name, people] : images) {
      const cv::Mat image = cv::imread((fs::path(dataset) / name).string(), cv::IMREAD_COLOR);
      if (image.empty()) throw urgr::Error("dataset " + dataset + ": cannot read " + name);

      auto start = std::chrono::steady_clock::now();
      std::vector<cv::Rect2f> plain;
      for (const auto& d : detector.detect(image)) plain.push_back(d.box);
      plain_ms += std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - start).count();

      urgr::PersonFinder finder(detector, finder_options);
      std::vector<cv::Rect2f> late;
      cv::Rect2f user_box;
      int passes = 0;
      for (int f = 0; f < frames; ++f) {
        start = std::chrono::steady_clock::now();
        const auto found = finder.find(image);
        strategy_ms += std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - start).count();
        ++strategy_frames;
        passes += found.passes;
        if (f >= frames - 4) {
          for (const auto& p : found.persons) late.push_back(p.box);
        }
        user_box = f == frames - 1 && found.user >= 0 ? found.persons[static_cast<std::size_t>(found.user)].box
                                                      : user_box;
        if (verbose && f == frames - 1) {
          std::cerr << name << " last frame:";
          for (const auto& p : found.persons) std::cerr << " id" << p.id << " " << p.box << " s=" << p.score;
          std::cerr << " user id " << found.user_id << " seen " << found.people_seen << "\n";
        }
      }
      for (const auto& person : people) {
        const long key = std::isfinite(person.distance_m) ? std::lround(person.distance_m / bin_m) : -1;
        Bin& bin = bins[key];
        ++bin.n;
        bin.height_px += person.box.height;
        bin.passes += static_cast<double>(passes) / frames;
        const bool p = covered(person.box, plain, iou_threshold);
        const bool s = covered(person.box, late, iou_threshold);
        const bool u = iou(user_box, person.box) >= iou_threshold;
        bin.plain += p;
        bin.strategy += s;
        bin.user += u;
        if (verbose) {
          std::cerr << name << " d=" << person.distance_m << " h=" << person.box.height << " plain=" << p
                    << " strategy=" << s << " user=" << u << "\n";
        }
      }
    }

    std::cout << "| distance (m) | people | mean height (px) | plain recall | strategy recall | user found | passes/frame |\n"
                 "|---|---|---|---|---|---|---|\n";
    Bin total;
    for (const auto& [key, bin] : bins) {
      std::cout << "| " << (key < 0 ? std::string("?") : std::to_string(static_cast<int>(std::lround(key * bin_m))))
                << " | " << bin.n << " | " << std::fixed << std::setprecision(0) << bin.height_px / bin.n << " | "
                << std::setprecision(2) << static_cast<double>(bin.plain) / bin.n << " | "
                << static_cast<double>(bin.strategy) / bin.n << " | " << static_cast<double>(bin.user) / bin.n << " | "
                << std::setprecision(1) << bin.passes / bin.n << " |\n";
      total.n += bin.n;
      total.plain += bin.plain;
      total.strategy += bin.strategy;
      total.user += bin.user;
    }
    std::cout << std::setprecision(3) << "all: " << total.n << " people, plain " << static_cast<double>(total.plain) / total.n
              << ", strategy " << static_cast<double>(total.strategy) / total.n << ", user "
              << static_cast<double>(total.user) / total.n << "; mean ms per frame: plain " << std::setprecision(1)
              << plain_ms / images.size() << ", strategy " << strategy_ms / strategy_frames << " (" << threads
              << " threads, input " << detector.inputSize().width << ")\n";
  } catch (const std::exception& e) {
    std::cerr << "urgr_detector_eval: " << e.what() << "\n";
    return 1;
  }
  return 0;
}
