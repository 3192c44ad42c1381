#include "urgr/person_detector.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <map>

#include <opencv2/dnn.hpp>
#include <opencv2/imgproc.hpp>

#include "urgr/error.hpp"
#include "urgr/model_sidecar.hpp"
#include "urgr/onnx_net.hpp"

namespace urgr {
namespace {

using nlohmann::json;

[[noreturn]] void failSidecar(const ModelSidecar& sidecar, const std::string& what) {
  throw Error("person detector sidecar " + sidecar.path + ": " + what);
}

int positiveInt(const ModelSidecar& sidecar, const json& output, const char* key) {
  if (!output.contains(key) || !output[key].is_number_integer() || output[key].get<int>() < 0) {
    failSidecar(sidecar, std::string("\"output.") + key + "\" must be a non-negative integer");
  }
  return output[key].get<int>();
}

std::vector<std::string> names(const ModelSidecar& sidecar, const json& output, const char* key,
                               std::size_t count) {
  if (!output.contains(key) || !output[key].is_array() || output[key].size() != count) {
    failSidecar(sidecar, std::string("\"output.") + key + "\" must list one output name per stride");
  }
  std::vector<std::string> out;
  for (const json& name : output[key]) {
    if (!name.is_string()) failSidecar(sidecar, std::string("\"output.") + key + "\" holds a non-string");
    out.push_back(name.get<std::string>());
  }
  return out;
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
  std::vector<int> strides;
  int reg_max = 0;
  int num_classes = 0;
  int person_class = 0;
  std::vector<std::string> outputs;  // class outputs (one per stride), then box outputs

  void readOutputSpec() {
    const json& output = sidecar.raw.at("output");
    if (!output.contains("strides") || !output["strides"].is_array() || output["strides"].empty()) {
      failSidecar(sidecar, "\"output.strides\" must be a non-empty array");
    }
    for (const json& stride : output["strides"]) {
      if (!stride.is_number_integer() || stride.get<int>() <= 0) failSidecar(sidecar, "bad \"output.strides\" entry");
      strides.push_back(stride.get<int>());
    }
    reg_max = positiveInt(sidecar, output, "reg_max");
    num_classes = positiveInt(sidecar, output, "num_classes");
    person_class = positiveInt(sidecar, output, "person_class");
    if (num_classes == 0 || person_class >= num_classes) failSidecar(sidecar, "\"output.person_class\" out of range");
    outputs = names(sidecar, output, "class_outputs", strides.size());
    const auto boxes = names(sidecar, output, "box_outputs", strides.size());
    outputs.insert(outputs.end(), boxes.begin(), boxes.end());
  }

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

  /// Decodes one stride level: sigmoid scores [N, classes], GFL distributions [N, 4*(reg_max+1)]
  /// over an fw x fh grid (row-major). Boxes are in net-input pixels.
  void decodeLevel(const ModelInputSpec& input, const cv::Mat& scores, const cv::Mat& boxes, int stride,
                   float threshold, std::vector<cv::Rect2d>& out_boxes, std::vector<float>& out_scores) const {
    const int fw = (input.width + stride - 1) / stride;
    const int fh = (input.height + stride - 1) / stride;
    const int cells = fw * fh;
    const int bins = reg_max + 1;
    if (scores.dims != 3 || boxes.dims != 3 || scores.size[1] != cells || boxes.size[1] != cells ||
        scores.size[2] != num_classes || boxes.size[2] != 4 * bins) {
      throw Error("person detector " + sidecar.onnx_file + ": output shapes at stride " + std::to_string(stride) +
                  " do not match the sidecar (grid " + std::to_string(fw) + "x" + std::to_string(fh) + ")");
    }
    const float* score = scores.ptr<float>();
    const float* dist = boxes.ptr<float>();
    for (int i = 0; i < cells; ++i) {
      const float p = score[static_cast<std::size_t>(i) * num_classes + person_class];
      if (!(p >= threshold)) continue;
      double side[4];
      for (int s = 0; s < 4; ++s) {
        const float* logits = dist + (static_cast<std::size_t>(i) * 4 + s) * bins;
        const float top = *std::max_element(logits, logits + bins);
        double sum = 0, expectation = 0;
        for (int b = 0; b < bins; ++b) {
          const double e = std::exp(static_cast<double>(logits[b] - top));
          sum += e;
          expectation += e * b;
        }
        side[s] = expectation / sum * stride;
      }
      const double cx = (i % fw + 0.5) * stride;
      const double cy = (i / fw + 0.5) * stride;
      out_boxes.emplace_back(cx - side[0], cy - side[1], side[0] + side[2], side[1] + side[3]);
      out_scores.push_back(p);
    }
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
      variant_net.forward(results, outputs);
    } catch (const cv::Exception& e) {
      if (options.threads > 0) cv::setNumThreads(saved_threads);
      throw Error("person detector " + sidecar.onnx_file + ": inference failed (" + e.msg + ")");
    }
    if (options.threads > 0) cv::setNumThreads(saved_threads);

    std::vector<cv::Rect2d> boxes;
    std::vector<float> scores;
    const std::size_t levels = strides.size();
    for (std::size_t level = 0; level < levels; ++level) {
      decodeLevel(spec.input, results[level], results[levels + level], strides[level], threshold, boxes, scores);
    }
    std::vector<int> keep;
    cv::dnn::NMSBoxes(boxes, scores, threshold, options.nms_threshold, keep);
    const double sx = static_cast<double>(image.cols) / spec.input.width;
    const double sy = static_cast<double>(image.rows) / spec.input.height;
    std::vector<PersonDetection> found;
    for (int k : keep) {
      // Clamp to the image: GFL distances may reach past the border for people cut by it.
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
  if (impl_->sidecar.output_kind != "nanodet_gfl") {
    failSidecar(impl_->sidecar, "output kind \"" + impl_->sidecar.output_kind + "\" is not \"nanodet_gfl\"");
  }
  impl_->readOutputSpec();
  impl_->chooseInputSize(onnx_path);
  impl_->sidecar.onnx_file = onnx_path;  // the file we load, for messages
  impl_->onnx_path = onnx_path;
  impl_->net = loadOnnxNet(onnx_path, impl_->sidecar);
  // Run once now, so that a graph that loads but cannot run (or has other outputs) fails at start-up.
  const auto names = impl_->net.getUnconnectedOutLayersNames();
  for (const std::string& wanted : impl_->outputs) {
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
