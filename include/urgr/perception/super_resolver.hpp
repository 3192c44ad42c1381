// HQ-Net exported by training/export_onnx.py, run through OpenCV DNN: restores the crop of a far,
// blurry user before classification.
#pragma once

#include <optional>
#include <string>
#include <vector>

#include <opencv2/core.hpp>
#include <opencv2/dnn.hpp>

#include "urgr/models/model_sidecar.hpp"

namespace urgr {

/// The edge image of HQ-Net's first path, computed outside the graph (Canny has no ONNX form).
struct CannySpec {
  std::string input_name;    // the graph input it feeds
  double gaussian_sigma = 1.4;
  double low = 0.1, high = 0.3;  // fractions of full scale (255)
};

class SuperResolver {
 public:
  /// Loads `onnx_path` and its sidecar. Throws urgr::Error naming the file when either is missing or
  /// corrupt, or the sidecar does not describe an image-to-image model.
  explicit SuperResolver(const std::string& onnx_path);

  /// The restored crop, BGR 8-bit, at the model's output size.
  cv::Mat enhance(const cv::Mat& crop_bgr);

  /// Every output the sidecar names ("restored" first, then diagnostics such as "attention"), as the
  /// raw float tensors of the graph: what the parity tests compare with PyTorch.
  std::vector<cv::Mat> forwardTensors(const cv::Mat& crop_bgr);

  cv::Size inputSize() const { return {sidecar_.input.width, sidecar_.input.height}; }
  const ModelSidecar& sidecar() const { return sidecar_; }

  /// Edges as the training code computes them: grey of the net-sized crop, Gaussian blur, Canny,
  /// as a 1x1xHxW blob of 0/1.
  static cv::Mat cannyBlob(const cv::Mat& crop_bgr, const CannySpec& spec);

 private:
  void setInputs(const cv::Mat& crop_bgr);

  ModelSidecar sidecar_;
  cv::dnn::Net net_;
  std::optional<CannySpec> canny_;
  ModelInputSpec output_;  // how to map the output tensor back to pixels (inverse of the normalisation)
  std::vector<cv::String> output_names_;
};

}  // namespace urgr
