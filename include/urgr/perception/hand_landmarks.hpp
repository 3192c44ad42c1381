// The 21 landmarks of a hand near enough to read its fingers, from a net trained on real hands
// (MediaPipe Hands' landmark model, converted to ONNX by scripts/convert_tfjs.py). It runs on a square
// crop around the hand, turned so that the forearm points up in the net's view (as MediaPipe feeds it
// a palm-aligned crop), and returns the landmarks in the frame's pixels. Hands under ~32 px are
// beyond it (on a 640x480 webcam, farther than ~3 m): the recognizer reads it only on larger ones.
//
// The crop: a square of `side` frame pixels centred on `centre`, rotated about it so that the frame
// direction `up` becomes the net input's up; sampled bicubic (black outside the frame) into the net's
// square input. Input size, colour order, normalisation, landmark names and output names come from
// the sidecar ("output.kind": "hand_landmarks_21").
#pragma once

#include <memory>
#include <string>
#include <vector>

#include <opencv2/core.hpp>

#include "urgr/models/model_sidecar.hpp"
#include "urgr/perception/pose_estimator.hpp"

namespace urgr {

struct HandLandmarks {
  std::vector<Keypoint> points;  // in the sidecar's order (wrist, thumb_cmc, ... pinky_tip), frame
                                 // pixels (pixel-centre coordinates); score = presence for every point
  float presence = 0;            // the net's confidence that its crop holds a hand, 0..1
  cv::Point2f centre;            // the crop it read: centre, side (frame pixels) and the up direction
  float side = 0;
  cv::Point2f up{0, -1};

  bool empty() const { return points.empty(); }
  const Keypoint* find(const std::string& name) const;
};

class HandLandmarker {
 public:
  /// Loads `onnx_path` and the sidecar beside it (checked against its sha256). Throws urgr::Error
  /// naming the file for a missing or corrupt model, a sidecar of another kind, or outputs that do not
  /// match the graph.
  explicit HandLandmarker(const std::string& onnx_path);
  ~HandLandmarker();
  HandLandmarker(HandLandmarker&&) noexcept;
  HandLandmarker& operator=(HandLandmarker&&) noexcept;

  /// The landmarks in the square crop described above. Empty (not an error) for a side below 2 px or
  /// above 4 x the frame's larger side, a non-finite centre or side, a square that misses the frame,
  /// or a zero `up`. Throws urgr::Error for an empty or non-8UC3 image.
  HandLandmarks estimate(const cv::Mat& bgr, cv::Point2f centre, float side, cv::Point2f up = {0, -1});

  /// The net input estimate() reads (BGR, the input size), for tests and overlays.
  cv::Mat netInput(const cv::Mat& bgr, cv::Point2f centre, float side, cv::Point2f up = {0, -1}) const;

  const std::vector<std::string>& landmarkNames() const;
  /// Pairs of landmark indices joined on a drawing (the sidecar's "skeleton").
  const std::vector<std::pair<int, int>>& bones() const;
  const ModelSidecar& sidecar() const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace urgr
