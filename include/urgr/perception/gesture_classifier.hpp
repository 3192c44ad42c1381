// GViT (or a baseline classifier) exported by training/export_onnx.py, run through OpenCV DNN.
#pragma once

#include <array>
#include <optional>
#include <string>
#include <vector>

#include <opencv2/core.hpp>
#include <opencv2/dnn.hpp>

#include "urgr/common/gesture.hpp"
#include "urgr/models/model_sidecar.hpp"

namespace urgr {

struct GestureScores {
  Gesture gesture = Gesture::None;
  float confidence = 0;                          // probability of `gesture`
  std::array<float, kGestureCount> probabilities{};  // indexed by gesture id
};

/// Scores from a classifier graph's raw output in `classes` order: softmax first when `logits`
/// (else the values are taken as probabilities), then summed per gesture id. Throws urgr::Error
/// naming `model` on a non-finite value.
GestureScores scoresFromOutput(std::vector<float> raw, const std::vector<Gesture>& classes, bool logits,
                               const std::string& model);

class GestureClassifier {
 public:
  /// Loads `onnx_path` and its sidecar and runs it once. Throws urgr::Error naming the file when either
  /// is missing or corrupt, the sidecar has no class list, or its "output.mirror_average" is not a
  /// boolean.
  explicit GestureClassifier(const std::string& onnx_path);

  /// Scores a BGR 8-bit crop (any size; resized to the input size as in training).
  GestureScores classify(const cv::Mat& crop_bgr);

  /// The graph's raw output (logits or probabilities, in the sidecar's class order). With the mirror
  /// read (sidecar "output.mirror_average": true, the reading the model was validated under) the mean
  /// of the outputs for the crop and for its mirror image (mirrorImage(), two forward passes: twice
  /// the cost); a gesture reads the same with either arm, so the two reads are of one label.
  std::vector<float> rawScores(const cv::Mat& crop_bgr);

  bool mirrorRead() const { return mirror_average_; }

  cv::Size inputSize() const { return {sidecar_.input.width, sidecar_.input.height}; }
  const ModelSidecar& sidecar() const { return sidecar_; }

 private:
  std::vector<float> forwardBlob(const cv::Mat& blob);

  ModelSidecar sidecar_;
  cv::dnn::Net net_;
  bool outputs_logits_ = true;
  bool mirror_average_ = false;
};

}  // namespace urgr
