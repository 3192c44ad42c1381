// urgr_bench: times the core Recognizer stage by stage over N frames (a clip, an image folder, a
// labelled dataset, or frames it renders itself), and prints median / p95 per stage, sustained frames
// per second, CPU use and peak RSS. The last line of its output is one JSON object with those figures.
// --pipelined runs the PipelinedRecognizer (person search and nets on two threads) instead of the
// sequential one; --dataset also scores the user box against the labels (the accuracy guard of the
// speed settings: the user found with IoU >= 0.5, per distance). --detect-every K runs the person
// search on every Kth frame only (boxes predicted between); --async runs it on its own thread
// (PipelinedRecognizer's asynchronous search) with the frames submitted at --rate Hz, as a camera
// hands them over (without a rate the frames would race past the search). --camera-rate HZ, in any
// mode, is a camera and urgr_node's subscriber instead: a frame arrives every 1/HZ s, one that arrives
// while the recognizer is still busy replaces the one waiting (a queue of one), so late frames are
// dropped rather than delayed; latency is then from each frame's arrival, and frames/s, recall and the
// stages count the frames delivered.
//
//   urgr_bench [--models DIR] [--classifier F | --hand-locator F --hand-classifier F] [--hand-mirror-read M]
//              [--hand-quick-read on|off]
//              [--source CLIP|FOLDER | --dataset DIR] [--frames N] [--warmup N] [--threads N] [--pipelined] [--window-input N] [--window-scale S] [--detector-input N]
//              [--tiles-tracked N] [--tiles-untracked N] [--full-every N] [--plain] [--detect-every K] [--predict-motion] [--[no-]follow-pose]
//              [--scene-cut-threshold T]
//              [--user-policy P]
//              [--async [--rate HZ] [--max-search-age S]] [--camera-rate HZ] [--release-memory] [--reference CMD]
// --release-memory leaves glibc's default of giving freed memory back (urgr/heap_tuning.hpp).
#include <sys/resource.h>

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <filesystem>
#include <iostream>
#include <fstream>
#include <map>
#include <mutex>
#include <optional>
#include <string>
#include <thread>
#include <vector>

#include <nlohmann/json.hpp>
#include <opencv2/core/utility.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "command_line.hpp"
#include "urgr/data/dataset.hpp"
#include "urgr/common/error.hpp"
#include "urgr/perception/frame_source.hpp"
#include "urgr/common/heap_tuning.hpp"
#include "urgr/perception/pipelined_recognizer.hpp"
#include "urgr/perception/recognizer.hpp"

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

/// The 1-minute load average: every timing on a shared machine is reported with it.
double loadAverage() {
  std::ifstream file("/proc/loadavg");
  double load = -1;
  file >> load;
  return load;
}

double iou(const cv::Rect2f& a, const cv::Rect2d& b) {
  const cv::Rect2d a2(a.x, a.y, a.width, a.height);
  const double inter = (a2 & b).area();
  const double uni = a2.area() + b.area() - inter;
  return uni > 0 ? inter / uni : 0.0;
}

int usage(std::ostream& out, int code) {
  out << "usage: urgr_bench [--models DIR] [--detector F] [--hqnet F] [--classifier F | --hand-locator F --hand-classifier F]\n"
         "                  [--hand-mirror-read model|on|off] [--hand-quick-read on|off]\n"
         "                  [--source CLIP|FOLDER | --dataset DIR] [--frames N] [--warmup N]\n"
         "                  [--threads N] [--pipelined] [--window-input N] [--window-scale S] [--detector-input N]\n"
         "                  [--tiles-tracked N] [--tiles-untracked N] [--full-every N] [--plain] [--detect-every K] [--predict-motion]\n"
         "                  [--[no-]follow-pose]\n"
         "                  [--scene-cut-threshold T (grey levels, 0 = off)]\n"
         "                  [--user-policy highest_score|largest_box|gesturing]\n"
         "                  [--async [--rate HZ (default 30)] [--max-search-age S] [--search-nice N]] [--release-memory]\n"
         "                  [--camera-rate HZ  (frames arrive at HZ; one arriving while the recognizer is busy replaces\n"
         "                                      the one waiting, as urgr_node's queue of one: late frames are dropped)]\n"
         "                  [--reference 'CMD'  (a reference pipeline printing a JSON line with \"fps\")]\n"
         "                  [--frames-out FILE  (one JSON line per timed frame: the user's box against the label)]\n";
  return code;
}

}  // namespace

int main(int argc, char** argv) {
  std::string models_dir = URGR_MODELS_DIR, source, dataset_dir, reference, frames_out;
  int frames_wanted = 200, warmup = 10, threads = 2;
  double rate_hz = 30;
  double camera_rate_hz = 0;  // 0: frames back to back (or paced at rate_hz for --async), none dropped
  bool pipelined = false, release_memory = false;
  urgr::RecognizerConfig config;
  urgr::tools::ModelFlags model_flags("urgr_bench");
  for (int i = 1; i < argc; ++i) {
    const std::string arg = argv[i];
    auto value = [&]() -> std::string {
      if (i + 1 >= argc) {
        std::cerr << "urgr_bench: " << arg << " needs a value\n";
        std::exit(2);
      }
      return argv[++i];
    };
    auto integer = [&]() {
      const std::string text = value();
      try {
        return std::stoi(text);
      } catch (const std::exception&) {
        std::cerr << "urgr_bench: " << arg << " needs an integer, got '" << text << "'\n";
        std::exit(2);
      }
    };
    if (arg == "--models") models_dir = value();
    else if (model_flags.take(arg, value)) continue;
    else if (arg == "--source") source = value();
    else if (arg == "--dataset") dataset_dir = value();
    else if (arg == "--frames") frames_wanted = integer();
    else if (arg == "--warmup") warmup = integer();
    else if (arg == "--threads") threads = integer();
    else if (arg == "--pipelined") pipelined = true;
    else if (arg == "--window-input") config.finder.window_input_size = integer();
    else if (arg == "--detector-input") config.detector.input_size = integer();
    else if (arg == "--window-scale") config.finder.window_scale = std::atof(value().c_str());
    else if (arg == "--tiles-tracked") config.finder.tiles_per_frame_tracked = integer();
    else if (arg == "--tiles-untracked") config.finder.tiles_per_frame = integer();
    else if (arg == "--user-policy") {
      const std::string name = value();
      try {
        config.finder.policy = urgr::userPolicyFromName(name);
      } catch (const urgr::Error& e) {
        std::cerr << "urgr_bench: --user-policy: " << e.what() << "\n";
        return 2;
      }
    }
    else if (arg == "--full-every") config.finder.full_frame_every = integer();
    else if (arg == "--plain") config.finder.small_person_search = false;
    else if (arg == "--detect-every") config.search.detect_every = integer();
    else if (arg == "--predict-motion") config.search.predict_motion = true;
    else if (arg == "--follow-pose") config.search.follow_pose = true;
    else if (arg == "--no-follow-pose") config.search.follow_pose = false;
    else if (arg == "--async") config.search.asynchronous = pipelined = true;
    else if (arg == "--rate") rate_hz = std::atof(value().c_str());
    else if (arg == "--camera-rate") {
      camera_rate_hz = std::atof(value().c_str());
      if (!(camera_rate_hz > 0 && camera_rate_hz <= 1000)) {
        std::cerr << "urgr_bench: --camera-rate needs a rate in (0, 1000] Hz\n";
        return 2;
      }
    }
    else if (arg == "--max-search-age") config.search.max_age_s = std::atof(value().c_str());
    else if (arg == "--scene-cut-threshold") config.search.scene_cut_threshold = std::atof(value().c_str());
    else if (arg == "--search-nice") config.search.search_nice = integer();
    else if (arg == "--release-memory") release_memory = true;
    else if (arg == "--reference") reference = value();
    else if (arg == "--frames-out") frames_out = value();
    else if (arg == "-h" || arg == "--help") return usage(std::cout, 0);
    else return usage(std::cerr, 2);
  }
  if (frames_wanted < 1 || warmup < 0 || threads < 1 || !(rate_hz > 0) || (!source.empty() && !dataset_dir.empty())) {
    return usage(std::cerr, 2);
  }
  cv::setNumThreads(threads);
  if (!release_memory && !urgr::keepFreedMemoryInHeap()) std::cerr << "urgr_bench: mallopt refused, heap left as is\n";

  try {
    model_flags.apply(models_dir, config);
  } catch (const urgr::Error& e) {
    std::cerr << "urgr_bench: " << e.what() << "\n";
    return 1;
  }

  try {
    const double load_start = loadAverage();
    // Decoding is timed too: frames are kept encoded in memory, as a camera driver hands them over.
    std::vector<std::vector<uchar>> encoded;
    std::vector<urgr::DatasetRecord> labels;  // one per encoded frame with --dataset
    if (!dataset_dir.empty()) {
      const urgr::Dataset dataset = urgr::Dataset::read(dataset_dir);
      for (const auto& record : dataset.records) {
        if (static_cast<int>(encoded.size()) >= frames_wanted) break;
        const std::string path = dataset.pathOf(record.image);
        std::ifstream file(path, std::ios::binary);
        if (!file) throw urgr::Error("dataset " + dataset_dir + ": cannot read " + path);
        encoded.emplace_back(std::istreambuf_iterator<char>(file), std::istreambuf_iterator<char>());
        labels.push_back(record);
      }
    } else if (source.empty()) {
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
    std::vector<double> decode_ms(static_cast<std::size_t>(frames_wanted));
    // --camera-rate: how long each frame waited between its arrival and its submission (0 otherwise).
    std::vector<double> queued_ms(static_cast<std::size_t>(frames_wanted));
    int frames_delivered = 0;
    struct Score {
      int frames = 0, user_found = 0;
    };
    std::map<double, Score> recall;  // by labelled distance
    std::map<int, json> frame_records;  // --frames-out, by frame
    std::string first_error;
    int stale_frames = 0, frames_with_user = 0, people_guessed = 0, scene_cuts = 0;
    int quick_answered = 0, quick_passed_on = 0;  // the hand stage's quick read
    std::mutex results_mutex;  // the pipelined recognizer delivers on its worker thread
    auto record = [&](int n, const urgr::Recognition& r, double latency) {
      std::lock_guard<std::mutex> lock(results_mutex);
      ms["decode"].push_back(decode_ms[static_cast<std::size_t>(n)]);
      ms["detect"].push_back(r.ms.detect);
      ms["crop"].push_back(r.ms.crop);
      if (r.enhanced) ms["hqnet"].push_back(r.ms.enhance);
      if (!r.pose.empty()) ms["pose"].push_back(r.ms.pose);
      if (!r.hand_landmarks.empty()) ms["hand_lmk"].push_back(r.ms.hand_landmarks);
      // hand_loc: the hand locator and the hand crop rule; hand_cls: the hand classifier.
      if (r.hand_located) ms["hand_loc"].push_back(r.ms.locate_hand);
      if (r.classified) ms[r.hand_located ? "hand_cls" : "gvit"].push_back(r.ms.classify);
      ms["total"].push_back(decode_ms[static_cast<std::size_t>(n)] + r.ms.total);
      ms["latency"].push_back(queued_ms[static_cast<std::size_t>(n)] + decode_ms[static_cast<std::size_t>(n)] + latency);
      ++frames_delivered;
      // search: the frames the person search ran on, in the frame's own path (the asynchronous
      // search's own durations are added after the run); box_age: how old the user's box is.
      if (r.search_age_frames == 0 && !r.search_stale) ms["search"].push_back(r.ms.detect);
      // user_guess: user_policy gesturing's gesture guess, on the searches where it read people (only a
      // frame's own search carries it).
      if (r.people_guessed > 0) {
        ms["user_guess"].push_back(r.ms.user_guess);
        people_guessed += r.people_guessed;
      }
      if (r.user_found() && config.search.asynchronous) ms["box_age"].push_back(r.search_age_ms);
      stale_frames += r.search_stale;
      quick_answered += r.hand_quick_read == urgr::QuickRead::kAnswered;
      quick_passed_on += r.hand_quick_read == urgr::QuickRead::kPassedOn;
      scene_cuts += r.scene_cut;
      frames_with_user += r.user_found();
      // The user's box against the labelled one (recall; --frames-out), where both exist.
      const urgr::DatasetRecord* label =
          labels.empty() || !labels[static_cast<std::size_t>(n) % labels.size()].person_box
              ? nullptr
              : &labels[static_cast<std::size_t>(n) % labels.size()];
      std::optional<double> label_iou;
      if (label != nullptr && r.user_found()) label_iou = iou(r.persons[static_cast<std::size_t>(r.user)].box, *label->person_box);
      if (!frames_out.empty()) {
        frame_records[n] = {{"frame", n}, {"user_found", r.user_found()}, {"user_id", r.seenUserId()},
                            {"search_age_frames", r.search_age_frames}, {"search_stale", r.search_stale},
                            {"user_followed", r.user_followed}, {"scene_cut", r.scene_cut}, {"latency_ms", latency},
                            {"iou_with_label", label_iou ? json(*label_iou) : json(nullptr)}};
      }
      if (label != nullptr) {
        Score& score = recall[label->distance_m];
        ++score.frames;
        score.user_found += label_iou && *label_iou >= 0.5;
      }
    };
    // Frame n of the timed run, or (timed = false) of the warm-up.
    auto decode = [&](int n, bool timed) {
      const auto t0 = Clock::now();
      cv::Mat frame = cv::imdecode(encoded[static_cast<std::size_t>(n) % encoded.size()], cv::IMREAD_COLOR);
      if (timed) decode_ms[static_cast<std::size_t>(n)] = std::chrono::duration<double, std::milli>(Clock::now() - t0).count();
      return frame;
    };

    std::unique_ptr<urgr::Recognizer> sequential;
    std::unique_ptr<urgr::PipelinedRecognizer> pipeline;
    bool recording = false;
    if (pipelined) {
      pipeline = std::make_unique<urgr::PipelinedRecognizer>(config, [&](urgr::PipelinedResult&& result) {
        if (!recording) return;
        if (!result.ok()) {
          std::lock_guard<std::mutex> lock(results_mutex);
          if (first_error.empty()) first_error = result.error;
          return;
        }
        record(static_cast<int>(result.tag), result.recognition, result.latency_ms);
      });
    } else {
      sequential = std::make_unique<urgr::Recognizer>(config);
    }
    urgr::Recognizer& recognizer = pipelined ? *pipeline->recognizer() : *sequential;
    std::cout << "# mode: "
              << (config.search.asynchronous ? "pipelined, asynchronous person search (frames at " +
                                                   std::to_string(camera_rate_hz > 0 ? camera_rate_hz : rate_hz) + " Hz)"
                  : pipelined                ? std::string("pipelined (person search | HQ-Net + GViT on a second thread)")
                                             : std::string("sequential"))
              << ", person search every " << config.search.detect_every << " frame(s)"
              << ", " << threads << " OpenCV thread(s), tracked window input "
              << (config.finder.window_input_size > 0 ? std::to_string(config.finder.window_input_size) : "= detector's")
              << ", tiles per tracked frame " << config.finder.tiles_per_frame_tracked << ", full frame every "
              << config.finder.full_frame_every << " tracked frames"
              << (camera_rate_hz > 0 ? ", a camera at " + std::to_string(camera_rate_hz) + " Hz into a queue of one" : std::string())
              << "\n";
    for (const auto& line : recognizer.describeStages()) std::cout << "# " << line << "\n";

    // The asynchronous search needs frames at camera pace: submitted back to back they would all be
    // located with the first search's boxes. 0: back to back.
    const double pace_hz = camera_rate_hz > 0 ? camera_rate_hz : config.search.asynchronous ? rate_hz : 0.0;
    const auto arrival = [&](Clock::time_point start, int n) {
      return start + std::chrono::duration_cast<Clock::duration>(std::chrono::duration<double>(n / pace_hz));
    };
    const auto pace = [&](Clock::time_point start, int n) {
      if (pace_hz > 0) std::this_thread::sleep_until(arrival(start, n));
    };
    const auto warmup_start = Clock::now();
    for (int n = 0; n < warmup; ++n) {
      pace(warmup_start, n);
      const cv::Mat frame = decode(n, false);
      if (pipelined) pipeline->submit(frame, &camera); else recognizer.recognize(frame, &camera);
    }
    // The scored sequence starts with nobody tracked, like a new session.
    if (pipelined) pipeline->reset(); else recognizer.reset();
    const std::size_t searches_before = pipeline && pipeline->searchStats() ? pipeline->searchStats()->search_ms.size() : 0;
    recording = true;
    const double cpu_start = cpuSeconds();
    const auto wall_start = Clock::now();
    int frames_dropped = 0;
    for (int n = 0; n < frames_wanted; ++n) {
      if (camera_rate_hz > 0) {
        // The newest frame that has arrived by now; those before it that arrived while the recognizer
        // was busy were replaced in the queue of one. None new yet: wait for the next.
        const double now_s = std::chrono::duration<double>(Clock::now() - wall_start).count();
        const int newest = std::min(frames_wanted - 1, static_cast<int>(now_s * camera_rate_hz));
        if (newest > n) {
          frames_dropped += newest - n;
          n = newest;
        }
      }
      pace(wall_start, n);
      if (camera_rate_hz > 0) {
        queued_ms[static_cast<std::size_t>(n)] =
            std::max(0.0, std::chrono::duration<double, std::milli>(Clock::now() - arrival(wall_start, n)).count());
      }
      const cv::Mat frame = decode(n, true);
      if (pipelined) {
        pipeline->submit(frame, &camera, static_cast<std::uint64_t>(n));
      } else {
        const auto t0 = Clock::now();
        const urgr::Recognition r = recognizer.recognize(frame, &camera);
        record(n, r, std::chrono::duration<double, std::milli>(Clock::now() - t0).count());
      }
    }
    if (pipelined) pipeline->flush();
    const double wall = std::chrono::duration<double>(Clock::now() - wall_start).count();
    const double cpu = cpuSeconds() - cpu_start;
    if (!first_error.empty()) throw urgr::Error("a frame failed: " + first_error);
    std::size_t searches = ms["search"].size();
    if (pipeline && pipeline->searchStats()) {
      const auto stats = *pipeline->searchStats();
      ms["search"].assign(stats.search_ms.begin() + static_cast<std::ptrdiff_t>(std::min(searches_before, stats.search_ms.size())),
                          stats.search_ms.end());
      searches = ms["search"].size();
      // The asynchronous search's guesses ran on its own thread: its record has them, not the frames'.
      ms["user_guess"].clear();
      for (std::size_t i = std::min(searches_before, stats.guess_ms.size()); i < stats.guess_ms.size(); ++i) {
        if (stats.guess_ms[i] > 0) ms["user_guess"].push_back(stats.guess_ms[i]);
      }
    }

    json out;
    out["frames"] = frames_wanted;
    out["frames_delivered"] = frames_delivered;
    // null without --camera-rate: every frame was handed over (none dropped)
    out["camera"] = camera_rate_hz > 0 ? json{{"rate_hz", camera_rate_hz}, {"frames_arrived", frames_wanted},
                                              {"frames_dropped", frames_dropped}}
                                       : json(nullptr);
    out["distinct_frames"] = encoded.size();
    out["threads"] = threads;
    out["mode"] = config.search.asynchronous ? "async" : pipelined ? "pipelined" : "sequential";
    out["heap_keeps_freed_memory"] = !release_memory;
    out["source"] = !dataset_dir.empty() ? dataset_dir : source.empty() ? "synthetic" : source;
    out["finder"] = {{"small_person_search", config.finder.small_person_search},
                     {"window_input_size", config.finder.window_input_size},
                     {"window_scale", config.finder.window_scale},
                     {"detector_input_size", config.detector.input_size},
                     {"tiles_per_frame_tracked", config.finder.tiles_per_frame_tracked},
                     {"tiles_per_frame", config.finder.tiles_per_frame},
                     {"full_frame_every", config.finder.full_frame_every},
                     {"user_policy", urgr::userPolicyName(config.finder.policy)}};
    out["search"] = {{"detect_every", config.search.detect_every},
                     {"predict_motion", config.search.predict_motion},
                     {"follow_pose", config.search.follow_pose},
                     {"asynchronous", config.search.asynchronous},
                     {"max_age_s", config.search.max_age_s},
                     {"scene_cut_threshold", config.search.scene_cut_threshold},
                     {"search_nice", config.search.search_nice},
                     {"scene_cuts", scene_cuts},
                     {"rate_hz", camera_rate_hz > 0 ? json(camera_rate_hz) : config.search.asynchronous ? json(rate_hz) : json(nullptr)},
                     {"searches", searches},
                     {"searches_per_s", searches / wall},
                     {"frames_with_user", frames_with_user},
                     // people the gesture guess read (user_policy gesturing), over the frames' own
                     // searches; null for the asynchronous search, whose guesses the frames do not see
                     {"people_guessed", config.search.asynchronous ? json(nullptr) : json(people_guessed)},
                     {"stale_frames", stale_frames}};
    std::printf("%-10s %9s %9s %9s %7s\n", "stage", "median_ms", "p95_ms", "mean_ms", "count");
    for (const char* stage : {"decode", "detect", "search", "user_guess", "crop", "pose", "hand_lmk", "hqnet", "gvit",
                              "hand_loc", "hand_cls",
                              "total", "latency", "box_age"}) {
      const Stats s = summarise(ms[stage]);
      std::printf("%-10s %9.2f %9.2f %9.2f %7zu\n", stage, s.median, s.p95, s.mean, ms[stage].size());
      out["stages"][stage] = {{"median_ms", s.median}, {"p95_ms", s.p95}, {"mean_ms", s.mean}, {"count", ms[stage].size()}};
    }
    out["fps"] = frames_delivered / wall;
    out["cpu_percent"] = 100.0 * cpu / wall;
    out["cpu_ms_per_frame"] = frames_delivered > 0 ? 1000.0 * cpu / frames_delivered : 0.0;
    out["peak_rss_mb"] = peakRssMb();
    out["loadavg_start"] = load_start;
    out["loadavg_end"] = loadAverage();
    out["models"] = {{"detector", config.detector_model}, {"hqnet", config.hqnet_model}, {"pose", config.pose_model},
                     {"hand_landmarks", config.hand_landmarks_model}, {"classifier", config.classifier_model},
                     {"hand_locator", config.hand_locator_model}, {"hand_classifier", config.hand_classifier_model},
                     {"hand_mirror_read", urgr::mirrorReadName(config.hand_mirror_read)},
                     {"hand_quick_locator", config.hand_quick_locator_model},
                     {"hand_quick_classifier", config.hand_quick_classifier_model},
                     {"hand_quick_min_confidence", config.hand_quick_min_confidence}};
    // The hand stage's quick read: on how many classified frames its answer stood alone.
    out["hand_quick_read"] = {{"answered", quick_answered}, {"passed_on", quick_passed_on}};
    if (quick_answered + quick_passed_on > 0) {
      std::printf("hand quick read: answered %d of %d frames, passed on %d to the hand stage\n", quick_answered,
                  quick_answered + quick_passed_on, quick_passed_on);
    }
    std::printf("person search: %zu searches (%.1f/s), %d of %d frames with a user, %d with no usable search\n", searches,
                searches / wall, frames_with_user, frames_delivered, stale_frames);
    if (camera_rate_hz > 0) {
      std::printf("camera at %.1f Hz: %d frames arrived, %d delivered, %d dropped while the recognizer was busy\n",
                  camera_rate_hz, frames_wanted, frames_delivered, frames_dropped);
    }
    std::printf("sustained %.1f frames/s, CPU %.0f%% (%.1f ms per frame), peak RSS %.0f MB, load average %.2f -> %.2f\n",
                out["fps"].get<double>(), out["cpu_percent"].get<double>(), out["cpu_ms_per_frame"].get<double>(),
                out["peak_rss_mb"].get<double>(), load_start, out["loadavg_end"].get<double>());
    if (!recall.empty()) {
      int frames = 0, found = 0;
      std::printf("%-12s %7s %10s\n", "distance_m", "frames", "user_found");
      for (const auto& [distance, score] : recall) {
        std::printf("%-12.1f %7d %10.3f\n", distance, score.frames, static_cast<double>(score.user_found) / score.frames);
        out["user_recall_by_distance"][std::to_string(static_cast<int>(std::lround(distance)))] =
            static_cast<double>(score.user_found) / score.frames;
        frames += score.frames;
        found += score.user_found;
      }
      out["user_recall"] = static_cast<double>(found) / frames;
      std::printf("user found (IoU >= 0.5 with the label) in %.3f of %d labelled frames\n", out["user_recall"].get<double>(), frames);
    }
    if (!frames_out.empty()) {
      std::ofstream lines(frames_out);
      for (const auto& [n, line] : frame_records) lines << line.dump() << "\n";
      if (!lines) throw urgr::Error("cannot write " + frames_out);
    }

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
