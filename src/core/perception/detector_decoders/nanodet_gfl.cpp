// NanoDet's GFL head (sidecar output kind "nanodet_gfl"): per stride, sigmoid class scores
// [1, cells, classes] and ltrb distance distributions [1, cells, 4 * (reg_max + 1)] over a row-major
// grid of cells; each side is the expectation of its softmax times the stride, around the cell's
// centre ((col + 0.5) * stride, (row + 0.5) * stride).
#include <algorithm>
#include <cmath>

#include <nlohmann/json.hpp>

#include "urgr/perception/detector_decoder.hpp"
#include "urgr/common/error.hpp"

namespace urgr {
namespace {

using nlohmann::json;

[[noreturn]] void failSidecar(const ModelSidecar& sidecar, const std::string& what) {
  throw Error("person detector sidecar " + sidecar.path + ": " + what);
}

int nonNegativeInt(const ModelSidecar& sidecar, const json& output, const char* key) {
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

class NanodetGflDecoder : public DetectorDecoder {
 public:
  explicit NanodetGflDecoder(const ModelSidecar& sidecar) : onnx_file_(sidecar.onnx_file) {
    const json& output = sidecar.raw.at("output");
    if (!output.contains("strides") || !output["strides"].is_array() || output["strides"].empty()) {
      failSidecar(sidecar, "\"output.strides\" must be a non-empty array");
    }
    for (const json& stride : output["strides"]) {
      if (!stride.is_number_integer() || stride.get<int>() <= 0) failSidecar(sidecar, "bad \"output.strides\" entry");
      strides_.push_back(stride.get<int>());
    }
    reg_max_ = nonNegativeInt(sidecar, output, "reg_max");
    num_classes_ = nonNegativeInt(sidecar, output, "num_classes");
    person_class_ = nonNegativeInt(sidecar, output, "person_class");
    if (num_classes_ == 0 || person_class_ >= num_classes_) {
      failSidecar(sidecar, "\"output.person_class\" out of range");
    }
    outputs_ = names(sidecar, output, "class_outputs", strides_.size());
    const auto boxes = names(sidecar, output, "box_outputs", strides_.size());
    outputs_.insert(outputs_.end(), boxes.begin(), boxes.end());
  }

  const std::vector<std::string>& outputNames() const override { return outputs_; }

  std::vector<DetectorCandidate> decode(const std::vector<cv::Mat>& outputs, const DetectorInputGeometry& geometry,
                                        float score_threshold) const override {
    const std::size_t levels = strides_.size();
    if (outputs.size() != 2 * levels) {
      throw Error("person detector " + onnx_file_ + ": " + std::to_string(outputs.size()) + " outputs, expected " +
                  std::to_string(2 * levels));
    }
    std::vector<DetectorCandidate> found;
    for (std::size_t level = 0; level < levels; ++level) {
      decodeLevel(geometry.net_input, outputs[level], outputs[levels + level], strides_[level], score_threshold, found);
    }
    return found;
  }

 private:
  void decodeLevel(const cv::Size& input, const cv::Mat& scores, const cv::Mat& boxes, int stride, float threshold,
                   std::vector<DetectorCandidate>& found) const {
    const int fw = (input.width + stride - 1) / stride;
    const int fh = (input.height + stride - 1) / stride;
    const int cells = fw * fh;
    const int bins = reg_max_ + 1;
    if (scores.dims != 3 || boxes.dims != 3 || scores.size[1] != cells || boxes.size[1] != cells ||
        scores.size[2] != num_classes_ || boxes.size[2] != 4 * bins) {
      throw Error("person detector " + onnx_file_ + ": output shapes at stride " + std::to_string(stride) +
                  " do not match the sidecar (grid " + std::to_string(fw) + "x" + std::to_string(fh) + ")");
    }
    const float* score = scores.ptr<float>();
    const float* dist = boxes.ptr<float>();
    for (int i = 0; i < cells; ++i) {
      const float p = score[static_cast<std::size_t>(i) * num_classes_ + person_class_];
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
      found.push_back({cv::Rect2d(cx - side[0], cy - side[1], side[0] + side[2], side[1] + side[3]), p});
    }
  }

  std::string onnx_file_;  // for messages
  std::vector<int> strides_;
  int reg_max_ = 0;
  int num_classes_ = 0;
  int person_class_ = 0;
  std::vector<std::string> outputs_;  // class outputs (one per stride), then box outputs
};

}  // namespace

URGR_REGISTER_DETECTOR_DECODER("nanodet_gfl", [](const ModelSidecar& sidecar) -> std::unique_ptr<DetectorDecoder> {
  return std::make_unique<NanodetGflDecoder>(sidecar);
})

}  // namespace urgr
