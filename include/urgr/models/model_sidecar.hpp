// The JSON sidecar written beside each exported model by training/export_onnx.py (and by the
// detector converter). It is the single contract between training and runtime: input size, colour
// order, normalisation, class order and crop rule are read from here, never copied into C++.
#pragma once

#include <array>
#include <optional>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>
#include <opencv2/core.hpp>

#include "urgr/common/gesture.hpp"

namespace urgr {

enum class ColorOrder { Rgb, Bgr };

struct ModelInputSpec {
  std::string name;            // input tensor name in the ONNX graph
  int width = 0;
  int height = 0;
  int channels = 3;
  ColorOrder color_order = ColorOrder::Rgb;
  double scale = 1.0;          // x = (pixel * scale - mean) / std, pixel in 0..255
  std::array<double, 3> mean{0, 0, 0};
  std::array<double, 3> std{1, 1, 1};
  int max_batch = 0;           // "max_batch": the most images the graph takes in one pass (0: not said,
                               // any). 1: a transformer's static token shapes, which OpenCV 4.6 cannot
                               // batch; the locator's mirror read is then two passes
};

struct ModelSidecar {
  std::string path;            // the sidecar file this was read from (for messages)
  std::string model;           // "person_detector", "hqnet", "gvit", ...
  std::string onnx_file;       // the ONNX file, resolved relative to the sidecar's folder
  std::string onnx_sha256;     // may be empty
  ModelInputSpec input;
  std::vector<std::string> output_names;
  std::string output_kind;     // "class_logits", "class_probabilities", "image", "nanodet_gfl"
  std::vector<Gesture> classes;  // classifiers: the gesture of each output index
  std::optional<double> crop_a;  // "crop": {"rule": "diag_over_a", "a": 6.5}
  nlohmann::json raw;          // the whole document, for model-specific blocks ("preprocess", "output")

  /// Reads and validates a sidecar. Throws urgr::Error naming the file and the bad field.
  static ModelSidecar load(const std::string& sidecar_path);

  /// The sidecar path for an ONNX path: "dir/x.onnx" -> "dir/x.json".
  static std::string pathFor(const std::string& onnx_path);

  /// Parses a document already in memory (`origin` names it in error messages).
  static ModelSidecar parse(const std::string& text, const std::string& origin);

  /// A BGR 8-bit image, resized (stretched) to the input size and normalised as the model was
  /// trained, as a 1xCxHxW float blob. Throws urgr::Error on an empty or non-8UC3 image.
  cv::Mat makeBlob(const cv::Mat& bgr) const;
};

/// The mirror image of a 1xCxHxW float blob: each H x W plane flipped left-right. Mirroring the blob,
/// not the image before its resize, is what training does (torch.flip of the resized tensor). The
/// "mirror read" of classifiers whose sidecar asks for it runs the net on the blob and on this and
/// averages the two outputs. Throws urgr::Error on anything but a single float blob.
cv::Mat mirrorImage(const cv::Mat& blob);

/// A batch of two: the blob, then mirrorImage(blob); the hand locator's mirror read, one pass on both.
cv::Mat withMirrorImage(const cv::Mat& blob);

}  // namespace urgr
