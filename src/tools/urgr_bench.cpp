// urgr_bench: times the core Recognizer stage by stage over N frames (a clip, an image folder, or
// frames it renders itself), and prints median / p95 per stage, sustained frames per second, CPU use
// and peak RSS. The last line of its output is one JSON object with those figures.
//
//   urgr_bench [--models DIR] [--source CLIP|FOLDER] [--frames N] [--warmup N] [--threads N]
//              [--reference CMD]
#include <sys/resource.h>

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <filesystem>
#include <iostream>
#include <map>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>
#include <opencv2/core/utility.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "urgr/error.hpp"
#include "urgr/frame_source.hpp"
#include "urgr/recognizer.hpp"

namespace {

namespace fs = std::filesystem;
using nlohmann::json;
using Clock = std::chrono::steady_clock;

struct Stats {
  double median = 0, p95 = 0, mean = 0;
};

Stats summarise(std::vector<double> values) {
  Stats s;
  if (values.empty()) return s;
  std::sort(values.begin(), values.end());
  s.median = values[values.size() / 2];
  s.p95 = values[std::min(values.size() - 1, static_cast<std::size_t>(0.95 * (values.size() - 1) + 0.5))];
  for (double v : values) s.mean += v;
  s.mean /= values.size();
  return s;
}

double cpuSeconds() {
  rusage usage{};
  getrusage(RUSAGE_SELF, &usage);
  return usage.ru_utime.tv_sec + usage.ru_stime.tv_sec + 1e-6 * (usage.ru_utime.tv_usec + usage.ru_stime.tv_usec);
}

double peakRssMb() {
  rusage usage{};
  getrusage(RUSAGE_SELF, &usage);
  return usage.ru_maxrss / 1024.0;  // Linux reports KiB
}

// Frames when no source is given: a grey street-like gradient with a dark figure at a few sizes, so
// the detector and the crop have work of the size a real frame gives.
std::vector<cv::Mat> syntheticFrames() {
  std::vector<cv::Mat> frames;
  for (int height_px : {40, 80, 160, 300}) {
    cv::Mat frame(480, 640, CV_8UC3);
    for (int y = 0; y < frame.rows; ++y) frame.row(y).setTo(cv::Scalar(90 + y / 6, 110 + y / 8, 120));
    const int x = 320 - height_px / 6, y = 360 - height_px;
    cv::rectangle(frame, cv::Rect(x, y, height_px / 3, height_px), cv::Scalar(40, 40, 60), cv::FILLED);
    cv::circle(frame, {x + height_px / 6, y - height_px / 10}, height_px / 10, cv::Scalar(80, 90, 150), cv::FILLED);
    std::vector<uchar> jpeg;
    cv::imencode(".jpg", frame, jpeg);
    frames.push_back(cv::imdecode(jpeg, cv::IMREAD_COLOR));
  }
  return frames;
}

}  // namespace

int main(int argc, char** argv) {
  std::string models_dir = URGR_MODELS_DIR, source, reference;
  int frames_wanted = 200, warmup = 10, threads = 2;
  for (int i = 1; i < argc; ++i) {
    const std::string arg = argv[i];
    auto value = [&]() -> std::string {
      if (i + 1 >= argc) {
        std::cerr << "urgr_bench: " << arg << " needs a value\n";
        std::exit(2);
      }
      return argv[++i];
    };
    if (arg == "--models") models_dir = value();
    else if (arg == "--source") source = value();
    else if (arg == "--frames") frames_wanted = std::stoi(value());
    else if (arg == "--warmup") warmup = std::stoi(value());
    else if (arg == "--threads") threads = std::stoi(value());
    else if (arg == "--reference") reference = value();
    else {
      std::cerr << "usage: urgr_bench [--models DIR] [--source CLIP|FOLDER] [--frames N] [--warmup N] [--threads N]\n"
                   "                  [--reference 'CMD'  (a reference pipeline printing a JSON line with \"fps\")]\n";
      return arg == "-h" || arg == "--help" ? 0 : 2;
    }
  }
  cv::setNumThreads(threads);

  urgr::RecognizerConfig config;
  auto model = [&](const char* file) {
    const auto path = fs::path(models_dir) / file;
    return fs::exists(path) ? path.string() : std::string();
  };
  config.detector_model = model("person_detector.onnx");
  config.hqnet_model = model("hqnet.onnx");
  config.classifier_model = model("gvit.onnx");

  try {
    urgr::Recognizer recognizer(config);
    for (const auto& line : recognizer.describeStages()) std::cout << "# " << line << "\n";

    // Decoding is timed too: frames are kept encoded in memory, as a camera driver hands them over.
    std::vector<std::vector<uchar>> encoded;
    if (source.empty()) {
      for (const auto& f : syntheticFrames()) {
        encoded.emplace_back();
        cv::imencode(".jpg", f, encoded.back());
      }
    } else {
      auto frames = urgr::FrameSource::open(source, {});
      cv::Mat frame;
      for (int n = 0; n < frames_wanted; ++n) {
        const auto status = frames->read(frame);
        if (status == urgr::FrameStatus::Ended) break;
        if (status != urgr::FrameStatus::Ok) continue;
        encoded.emplace_back();
        cv::imencode(".jpg", frame, encoded.back());
      }
    }
    if (encoded.empty()) throw urgr::Error("no frames to benchmark");

    const urgr::CameraIntrinsics camera = urgr::CameraIntrinsics::fromFieldOfView(640, 480, 65.0 * M_PI / 180.0);
    std::map<std::string, std::vector<double>> ms;
    for (int n = 0; n < warmup; ++n) recognizer.recognize(cv::imdecode(encoded[n % encoded.size()], cv::IMREAD_COLOR), &camera);
    const double cpu_start = cpuSeconds();
    const auto wall_start = Clock::now();
    for (int n = 0; n < frames_wanted; ++n) {
      const auto t0 = Clock::now();
      const cv::Mat frame = cv::imdecode(encoded[n % encoded.size()], cv::IMREAD_COLOR);
      const double decode = std::chrono::duration<double, std::milli>(Clock::now() - t0).count();
      const urgr::Recognition r = recognizer.recognize(frame, &camera);
      ms["decode"].push_back(decode);
      ms["detect"].push_back(r.ms.detect);
      ms["crop"].push_back(r.ms.crop);
      if (r.enhanced) ms["hqnet"].push_back(r.ms.enhance);
      if (r.classified) ms["gvit"].push_back(r.ms.classify);
      ms["total"].push_back(decode + r.ms.total);
    }
    const double wall = std::chrono::duration<double>(Clock::now() - wall_start).count();
    const double cpu = cpuSeconds() - cpu_start;

    json out;
    out["frames"] = frames_wanted;
    out["distinct_frames"] = encoded.size();
    out["threads"] = threads;
    out["source"] = source.empty() ? "synthetic" : source;
    std::printf("%-8s %9s %9s %9s %7s\n", "stage", "median_ms", "p95_ms", "mean_ms", "count");
    for (const char* stage : {"decode", "detect", "crop", "hqnet", "gvit", "total"}) {
      const Stats s = summarise(ms[stage]);
      std::printf("%-8s %9.2f %9.2f %9.2f %7zu\n", stage, s.median, s.p95, s.mean, ms[stage].size());
      out["stages"][stage] = {{"median_ms", s.median}, {"p95_ms", s.p95}, {"mean_ms", s.mean}, {"count", ms[stage].size()}};
    }
    out["fps"] = frames_wanted / wall;
    out["cpu_percent"] = 100.0 * cpu / wall;
    out["peak_rss_mb"] = peakRssMb();
    out["models"] = {{"detector", config.detector_model}, {"hqnet", config.hqnet_model}, {"classifier", config.classifier_model}};
    std::printf("sustained %.1f frames/s, CPU %.0f%%, peak RSS %.0f MB\n", out["fps"].get<double>(),
                out["cpu_percent"].get<double>(), out["peak_rss_mb"].get<double>());

    if (!reference.empty()) {
      // The reference prints one JSON line with "fps" last; the speed ratio is the headline figure.
      std::FILE* pipe = popen(reference.c_str(), "r");
      if (pipe == nullptr) throw urgr::Error("cannot run reference pipeline: " + reference);
      std::string last, line;
      char buffer[4096];
      while (std::fgets(buffer, sizeof buffer, pipe) != nullptr) {
        line = buffer;
        if (!line.empty() && line[0] == '{') last = line;
      }
      const int rc = pclose(pipe);
      if (rc != 0 || last.empty()) throw urgr::Error("reference pipeline failed (exit " + std::to_string(rc) + "): " + reference);
      const json ref = json::parse(last);
      out["reference"] = ref;
      out["speedup_vs_reference"] = out["fps"].get<double>() / ref.at("fps").get<double>();
      std::printf("reference pipeline %.1f frames/s: urgr is %.2fx faster\n", ref.at("fps").get<double>(),
                  out["speedup_vs_reference"].get<double>());
    }
    std::cout << out.dump() << std::endl;
  } catch (const std::exception& e) {
    std::cerr << "urgr_bench: " << e.what() << "\n";
    return 1;
  }
  return 0;
}
