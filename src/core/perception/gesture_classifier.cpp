#include "urgr/perception/gesture_classifier.hpp"

#include <algorithm>
#include <cmath>

#include "urgr/common/error.hpp"
#include "urgr/models/onnx_net.hpp"

namespace urgr {

GestureClassifier::GestureClassifier(const std::string& onnx_path)
    : sidecar_(ModelSidecar::load(ModelSidecar::pathFor(onnx_path))), net_(loadOnnxNet(onnx_path, sidecar_)) {
  if (sidecar_.classes.empty()) throw Error("classifier sidecar " + sidecar_.path + ": has no \"classes\"");
  if (sidecar_.output_kind == "class_probabilities") {
    outputs_logits_ = false;
  } else if (sidecar_.output_kind != "class_logits") {
    throw Error("classifier sidecar " + sidecar_.path + ": \"output.kind\" must be \"class_logits\" or "
                "\"class_probabilities\", got \"" + sidecar_.output_kind + "\"");
  }
  const auto& output = sidecar_.raw.contains("output") ? sidecar_.raw["output"] : nlohmann::json::object();
  if (output.is_object() && output.contains("mirror_average")) {  // absent in sidecars that predate it: no
    if (!output["mirror_average"].is_boolean()) {
      throw Error("classifier sidecar " + sidecar_.path + ": \"output.mirror_average\" must be true or false, got " +
                  output["mirror_average"].dump());
    }
    mirror_average_ = output["mirror_average"].get<bool>();
  }
  // Run once now: a graph that loads but does not fit its sidecar (input size, class count) must fail
  // at start-up, naming the files, not on the first frame.
  rawScores(cv::Mat(inputSize(), CV_8UC3, cv::Scalar::all(127)));
}

std::vector<float> GestureClassifier::forwardBlob(const cv::Mat& blob) {
  cv::Mat out;
  try {
    net_.setInput(blob, sidecar_.input.name);
    out = sidecar_.output_names.empty() ? net_.forward() : net_.forward(sidecar_.output_names.front());
  } catch (const cv::Exception& e) {
    throw Error("classifier " + sidecar_.onnx_file + ": inference failed; does " + sidecar_.path +
                " describe this graph? (" + e.msg + ")");
  }
  if (out.total() != sidecar_.classes.size()) {
    throw Error("classifier " + sidecar_.onnx_file + ": produced " + std::to_string(out.total()) +
                " scores but its sidecar lists " + std::to_string(sidecar_.classes.size()) + " classes");
  }
  const float* raw = out.ptr<float>();
  return std::vector<float>(raw, raw + out.total());
}

std::vector<float> GestureClassifier::rawScores(const cv::Mat& crop_bgr) {
  const cv::Mat blob = sidecar_.makeBlob(crop_bgr);
  std::vector<float> scores = forwardBlob(blob);
  if (mirror_average_) {
    // Two passes, not a batch of two (the hand locator's way): classifier graphs exported at batch 1
    // (GViT's class token, the pretrained backbone's shapes) do not run a batch in OpenCV 4.6, and the
    // locator's batch cost as much as two passes in urgr_bench.
    const std::vector<float> other = forwardBlob(mirrorImage(blob));
    for (std::size_t i = 0; i < scores.size(); ++i) scores[i] = 0.5f * (scores[i] + other[i]);
  }
  return scores;
}

GestureScores scoresFromOutput(std::vector<float> raw, const std::vector<Gesture>& classes, bool logits,
                               const std::string& model) {
  if (logits) {
    const float top = *std::max_element(raw.begin(), raw.end());
    float sum = 0;
    for (float& p : raw) sum += (p = std::exp(p - top));
    for (float& p : raw) p /= sum;
  }
  GestureScores scores;
  for (std::size_t i = 0; i < raw.size(); ++i) {
    if (!std::isfinite(raw[i])) throw Error(model + ": non-finite output");
    scores.probabilities[static_cast<std::size_t>(gestureId(classes[i]))] += raw[i];
  }
  const auto best = std::max_element(scores.probabilities.begin(), scores.probabilities.end());
  scores.gesture = kAllGestures[static_cast<std::size_t>(best - scores.probabilities.begin())];
  scores.confidence = *best;
  return scores;
}

GestureScores GestureClassifier::classify(const cv::Mat& crop_bgr) {
  return scoresFromOutput(rawScores(crop_bgr), sidecar_.classes, outputs_logits_, "classifier " + sidecar_.onnx_file);
}

}  // namespace urgr
