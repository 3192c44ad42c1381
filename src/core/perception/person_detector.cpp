#include "urgr/perception/person_detector.hpp"

#include <algorithm>
#include <map>

#include <opencv2/dnn.hpp>
#include <opencv2/imgproc.hpp>

#include "urgr/perception/detector_decoder.hpp"
#include "urgr/common/error.hpp"
#include "urgr/models/model_sidecar.hpp"
#include "urgr/models/onnx_net.hpp"

namespace urgr {
namespace {

using nlohmann::json;

[[noreturn]] void failSidecar(const ModelSidecar& sidecar, const std::string& what) {
  throw Error("person detector sidecar " + sidecar.path + ": " + what);
}

}  // namespace

struct PersonDetector::Impl {
  /// One net input size: the sidecar's input spec resized to it, and its own net.
  struct Variant {
    ModelSidecar sidecar;
    cv::dnn::Net net;
  };
  ModelSidecar sidecar;  // input spec resized to the net input actually used
  cv::dnn::Net net;
  std::map<int, Variant> other_sizes;  // prepared by prepareInputSize()
  std::string onnx_path;
  PersonDetectorOptions options;
  std::unique_ptr<DetectorDecoder> decoder;  // chosen by the sidecar's "output.kind"

  /// Resizes `spec`'s input to `size` x `size` where the sidecar allows it; throws naming the size.
  static void resizeInput(ModelSidecar& spec, int size, const std::string& onnx_path) {
    const json& input = spec.raw.at("input");
    const int multiple = input.value("any_size_multiple_of", 0);
    const int trained = spec.input.width;
    const bool allowed = size == trained && size == spec.input.height;
    if (!allowed && (multiple <= 0 || size % multiple != 0 || size < multiple)) {
      throw Error("person detector " + onnx_path + ": input_size " + std::to_string(size) +
                  " is not supported (the sidecar allows " +
                  (multiple > 0 ? "multiples of " + std::to_string(multiple) : std::to_string(trained) + " only") + ")");
    }
    spec.input.width = spec.input.height = size;
  }

  void chooseInputSize(const std::string& path) {
    if (options.input_size != 0) resizeInput(sidecar, options.input_size, path);
  }

  std::vector<PersonDetection> run(const cv::Mat& image, cv::Point2d offset, float threshold) {
    return run(sidecar, net, image, offset, threshold);
  }

  std::vector<PersonDetection> run(const ModelSidecar& spec, cv::dnn::Net& variant_net, const cv::Mat& image,
                                   cv::Point2d offset, float threshold) {
    const cv::Mat blob = spec.makeBlob(image);
    std::vector<cv::Mat> results;
    const int saved_threads = cv::getNumThreads();
    if (options.threads > 0) cv::setNumThreads(options.threads);
    try {
      variant_net.setInput(blob, spec.input.name);
      variant_net.forward(results, decoder->outputNames());
    } catch (const cv::Exception& e) {
      if (options.threads > 0) cv::setNumThreads(saved_threads);
      throw Error("person detector " + sidecar.onnx_file + ": inference failed (" + e.msg + ")");
    }
    if (options.threads > 0) cv::setNumThreads(saved_threads);

    const DetectorInputGeometry geometry{cv::Size(spec.input.width, spec.input.height), image.size()};
    const std::vector<DetectorCandidate> candidates = decoder->decode(results, geometry, threshold);
    std::vector<cv::Rect2d> boxes;
    std::vector<float> scores;
    boxes.reserve(candidates.size());
    scores.reserve(candidates.size());
    for (const DetectorCandidate& candidate : candidates) {
      boxes.push_back(candidate.box);
      scores.push_back(candidate.score);
    }
    std::vector<int> keep;
    cv::dnn::NMSBoxes(boxes, scores, threshold, options.nms_threshold, keep);
    const double sx = geometry.imagePixelsPerNetPixelX();
    const double sy = geometry.imagePixelsPerNetPixelY();
    std::vector<PersonDetection> found;
    for (int k : keep) {
      // Clamp to the image: decoded sides may reach past the border for people cut by it.
      const cv::Rect2d& b = boxes[static_cast<std::size_t>(k)];
      const double x0 = std::clamp(b.x * sx, 0.0, static_cast<double>(image.cols));
      const double y0 = std::clamp(b.y * sy, 0.0, static_cast<double>(image.rows));
      const double x1 = std::clamp((b.x + b.width) * sx, 0.0, static_cast<double>(image.cols));
      const double y1 = std::clamp((b.y + b.height) * sy, 0.0, static_cast<double>(image.rows));
      if (x1 <= x0 || y1 <= y0) continue;
      found.push_back({cv::Rect2f(static_cast<float>(x0 + offset.x), static_cast<float>(y0 + offset.y),
                                  static_cast<float>(x1 - x0), static_cast<float>(y1 - y0)),
                       scores[static_cast<std::size_t>(k)]});
    }
    std::stable_sort(found.begin(), found.end(),
                     [](const PersonDetection& a, const PersonDetection& b) { return a.score > b.score; });
    return found;
  }
};

PersonDetector::PersonDetector(const std::string& onnx_path, const PersonDetectorOptions& options)
    : impl_(std::make_unique<Impl>()) {
  if (!(options.score_threshold > 0.0f && options.score_threshold <= 1.0f)) {
    throw Error("person detector: score_threshold must be in (0, 1], got " + std::to_string(options.score_threshold));
  }
  if (!(options.nms_threshold > 0.0f && options.nms_threshold <= 1.0f)) {
    throw Error("person detector: nms_threshold must be in (0, 1], got " + std::to_string(options.nms_threshold));
  }
  if (options.threads < 0) throw Error("person detector: threads must be >= 0, got " + std::to_string(options.threads));
  if (options.input_size < 0) {
    throw Error("person detector: input_size must be >= 0, got " + std::to_string(options.input_size));
  }
  impl_->options = options;
  impl_->sidecar = ModelSidecar::load(ModelSidecar::pathFor(onnx_path));
  if (impl_->sidecar.model != "person_detector") {
    failSidecar(impl_->sidecar, "describes model \"" + impl_->sidecar.model + "\", not \"person_detector\"");
  }
  impl_->sidecar.onnx_file = onnx_path;  // the file we load, for messages
  impl_->decoder = makeDetectorDecoder(impl_->sidecar);
  impl_->chooseInputSize(onnx_path);
  impl_->onnx_path = onnx_path;
  impl_->net = loadOnnxNet(onnx_path, impl_->sidecar);
  // Run once now, so that a graph that loads but cannot run (or has other outputs) fails at start-up.
  const auto names = impl_->net.getUnconnectedOutLayersNames();
  for (const std::string& wanted : impl_->decoder->outputNames()) {
    if (std::find(names.begin(), names.end(), wanted) == names.end()) {
      throw Error("person detector " + onnx_path + ": the graph has no output \"" + wanted + "\" named by " +
                  impl_->sidecar.path);
    }
  }
  impl_->run(cv::Mat(impl_->sidecar.input.height, impl_->sidecar.input.width, CV_8UC3, cv::Scalar::all(127)),
             cv::Point2d(), options.score_threshold);
}

PersonDetector::~PersonDetector() = default;
PersonDetector::PersonDetector(PersonDetector&&) noexcept = default;
PersonDetector& PersonDetector::operator=(PersonDetector&&) noexcept = default;

std::vector<PersonDetection> PersonDetector::detect(const cv::Mat& bgr) {
  if (bgr.empty() || bgr.type() != CV_8UC3) {
    throw Error("person detector: expects a non-empty 8-bit 3-channel BGR frame");
  }
  return impl_->run(bgr, cv::Point2d(), impl_->options.score_threshold);
}

std::vector<PersonDetection> PersonDetector::detectIn(const cv::Mat& bgr, const cv::Rect& region) {
  return detectIn(bgr, region, impl_->options.score_threshold);
}

std::vector<PersonDetection> PersonDetector::detectIn(const cv::Mat& bgr, const cv::Rect& region,
                                                      float score_threshold) {
  return detectIn(bgr, region, score_threshold, 0);
}

void PersonDetector::prepareInputSize(int input_size) {
  if (input_size < 0) throw Error("person detector: input_size must be >= 0, got " + std::to_string(input_size));
  if (input_size == 0 || input_size == impl_->sidecar.input.width || impl_->other_sizes.count(input_size) > 0) return;
  Impl::Variant variant{impl_->sidecar, loadOnnxNet(impl_->onnx_path, impl_->sidecar)};
  Impl::resizeInput(variant.sidecar, input_size, impl_->onnx_path);
  impl_->run(variant.sidecar, variant.net, cv::Mat(input_size, input_size, CV_8UC3, cv::Scalar::all(127)),
             cv::Point2d(), impl_->options.score_threshold);
  impl_->other_sizes.emplace(input_size, std::move(variant));
}

std::vector<PersonDetection> PersonDetector::detectIn(const cv::Mat& bgr, const cv::Rect& region,
                                                      float score_threshold, int input_size) {
  Impl::Variant* variant = nullptr;
  if (input_size != 0 && input_size != impl_->sidecar.input.width) {
    const auto found = impl_->other_sizes.find(input_size);
    if (found == impl_->other_sizes.end()) {
      throw Error("person detector: input_size " + std::to_string(input_size) + " was not prepared (prepareInputSize)");
    }
    variant = &found->second;
  }
  if (!(score_threshold > 0.0f && score_threshold <= 1.0f)) {
    throw Error("person detector: score threshold must be in (0, 1], got " + std::to_string(score_threshold));
  }
  if (bgr.empty() || bgr.type() != CV_8UC3) {
    throw Error("person detector: expects a non-empty 8-bit 3-channel BGR frame");
  }
  const cv::Rect clipped = region & cv::Rect(0, 0, bgr.cols, bgr.rows);
  if (clipped.width < 2 || clipped.height < 2) {
    throw Error("person detector: region " + std::to_string(region.x) + "," + std::to_string(region.y) + " " +
                std::to_string(region.width) + "x" + std::to_string(region.height) + " lies outside the " +
                std::to_string(bgr.cols) + "x" + std::to_string(bgr.rows) + " frame");
  }
  if (variant != nullptr) {
    return impl_->run(variant->sidecar, variant->net, bgr(clipped), cv::Point2d(clipped.x, clipped.y), score_threshold);
  }
  return impl_->run(bgr(clipped), cv::Point2d(clipped.x, clipped.y), score_threshold);
}

float PersonDetector::scoreThreshold() const { return impl_->options.score_threshold; }

cv::Size PersonDetector::inputSize() const { return {impl_->sidecar.input.width, impl_->sidecar.input.height}; }

}  // namespace urgr
