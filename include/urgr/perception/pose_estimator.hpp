// Body pose of the user from a net trained on real people (a MoveNet or BlazePose graph converted to
// ONNX by scripts/convert_tfjs.py). It runs on the user's crop, never on the whole frame: a square
// around the person box, widened by the sidecar's margin and upscaled to the net input, so that a
// 40-60 px far user fills the net's view. Everything model-specific (input size, colour order,
// normalisation, keypoint names and order, the crop margin, how the outputs decode) comes from the
// JSON sidecar beside the ONNX file.
//
// The crop ("crop": {"rule": "square_box", "scale": s}): the person box clipped to the image, a square
// of side max(w, h) * s around the clipped box's centre, its corner and side rounded to whole pixels
// (half up); parts of the square outside the image are black (zeros, as MoveNet's own crop-and-resize
// pads); the square is resized to the net input with INTER_CUBIC when upscaling (a far user) and
// INTER_AREA when shrinking. scripts/validate_tfjs.py holds the same rule in Python, and the decode
// ("output.kind": "movenet_singlepose": MoveNet's own ArgMax/GatherNd decoder with the constants the
// converter read from the TF.js graph); both are checked against the TF.js graph's output.
#pragma once

#include <memory>
#include <string>
#include <string_view>
#include <vector>

#include <opencv2/core.hpp>

#include "urgr/models/model_sidecar.hpp"

namespace urgr {

struct Keypoint {
  std::string name;   // as the sidecar's "keypoints" names it ("left_wrist", ...; COCO names for MoveNet)
  cv::Point2f point;  // in the pixels of the image estimate() was given, pixel-centre coordinates
                      // (pixel (i, j) spans i-0.5..i+0.5), as cv::Point indexes pixels
  float score = 0;    // the net's confidence in this keypoint, 0..1
};

struct Pose {
  std::vector<Keypoint> keypoints;  // in the sidecar's order; empty when no pose was estimated
  cv::Rect2f crop;                  // the square of the image the net read (may reach past its edges)

  bool empty() const { return keypoints.empty(); }
  /// The keypoint of this name, or null.
  const Keypoint* find(std::string_view name) const;
};

class PoseEstimator {
 public:
  /// Loads `onnx_path` and the sidecar beside it (checked against the sidecar's sha256). Throws
  /// urgr::Error naming the file for a missing or corrupt model, a sidecar that is not a pose
  /// estimator's, or one whose outputs do not match the graph.
  explicit PoseEstimator(const std::string& onnx_path);
  ~PoseEstimator();
  PoseEstimator(PoseEstimator&&) noexcept;
  PoseEstimator& operator=(PoseEstimator&&) noexcept;

  /// The pose of the person in `box` (pixels of `bgr`). An empty pose, not an error, for a box that is
  /// empty, not finite, smaller than 2 px or wholly outside the image. Throws urgr::Error for an
  /// empty or non-8UC3 image, or a net whose outputs do not have the shapes the sidecar declares.
  Pose estimate(const cv::Mat& bgr, const cv::Rect2f& box);

  /// The net input estimate() reads for `box`: the square crop resized to the input size, BGR; empty
  /// for a box that gives an empty pose. `crop`, when given, receives the square (empty likewise).
  /// For tests and overlays; throws like estimate() on a bad image.
  cv::Mat netInput(const cv::Mat& bgr, const cv::Rect2f& box, cv::Rect2f* crop = nullptr) const;

  /// The keypoint names in output order.
  const std::vector<std::string>& keypointNames() const;
  const ModelSidecar& sidecar() const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace urgr
