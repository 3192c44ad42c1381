// urgr_bench_detector: PersonDetector latency (preprocessing + net + decoding + NMS) per input size,
// median and p95 over --runs frames after --warmup, on --threads OpenCV threads.
//
//   urgr_bench_detector [--model F] [--sizes 416,320] [--threads 2] [--runs 50] [--warmup 5] [--image F]
// Without --image the frame is a fixed 640x480 noise image (the timing does not depend on content
// except the few boxes decoded). The CPU column is the process CPU time per call summed over threads:
// unlike wall time it hardly grows when other processes compete for the cores.
#include <algorithm>
#include <chrono>
#include <ctime>
#include <iomanip>
#include <iostream>
#include <sstream>

#include <opencv2/core/utility.hpp>
#include <opencv2/imgcodecs.hpp>

#include "urgr/common/error.hpp"
#include "urgr/perception/person_detector.hpp"

namespace {

double percentile(std::vector<double> values, double q) {
  std::sort(values.begin(), values.end());
  const double rank = q * (values.size() - 1);
  const auto low = static_cast<std::size_t>(rank);
  const auto high = std::min(low + 1, values.size() - 1);
  return values[low] + (rank - low) * (values[high] - values[low]);
}

int usage() {
  std::cerr << "usage: urgr_bench_detector [--model F] [--sizes 416,320] [--threads 2] [--runs 50] [--warmup 5] "
               "[--image F]\n";
  return 2;
}

}  // namespace

int main(int argc, char** argv) {
  std::string model = URGR_MODELS_DIR "/person_detector.onnx", image_path, sizes_text = "416,320";
  int threads = 2, runs = 50, warmup = 5;
  for (int i = 1; i < argc; ++i) {
    const std::string arg = argv[i];
    if (i + 1 >= argc) return usage();
    const std::string value = argv[++i];
    try {
      if (arg == "--model") model = value;
      else if (arg == "--sizes") sizes_text = value;
      else if (arg == "--threads") threads = std::stoi(value);
      else if (arg == "--runs") runs = std::stoi(value);
      else if (arg == "--warmup") warmup = std::stoi(value);
      else if (arg == "--image") image_path = value;
      else return usage();
    } catch (const std::exception&) {
      return usage();
    }
  }
  if (runs < 1 || warmup < 0 || threads < 1) return usage();
  try {
    cv::setNumThreads(threads);
    cv::Mat frame(480, 640, CV_8UC3);
    if (image_path.empty()) {
      cv::RNG(3).fill(frame, cv::RNG::UNIFORM, 0, 256);
    } else {
      frame = cv::imread(image_path, cv::IMREAD_COLOR);
      if (frame.empty()) throw urgr::Error("cannot read image " + image_path);
    }
    std::cout << "| input | median ms | p95 ms | median CPU ms (all threads) | runs | threads |\n"
                 "|---|---|---|---|---|---|\n";
    std::stringstream sizes(sizes_text);
    std::string size;
    while (std::getline(sizes, size, ',')) {
      urgr::PersonDetectorOptions options;
      options.input_size = std::stoi(size);
      urgr::PersonDetector detector(model, options);
      std::vector<double> ms, cpu_ms;
      for (int r = 0; r < warmup + runs; ++r) {
        const auto start = std::chrono::steady_clock::now();
        const std::clock_t cpu_start = std::clock();
        detector.detect(frame);
        const double cpu = 1000.0 * static_cast<double>(std::clock() - cpu_start) / CLOCKS_PER_SEC;
        const double elapsed = std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - start).count();
        if (r >= warmup) {
          ms.push_back(elapsed);
          cpu_ms.push_back(cpu);
        }
      }
      std::cout << "| " << options.input_size << " | " << std::fixed << std::setprecision(1) << percentile(ms, 0.5)
                << " | " << percentile(ms, 0.95) << " | " << percentile(cpu_ms, 0.5) << " | " << runs << " | "
                << threads << " |\n";
    }
  } catch (const std::exception& e) {
    std::cerr << "urgr_bench_detector: " << e.what() << "\n";
    return 1;
  }
  return 0;
}
