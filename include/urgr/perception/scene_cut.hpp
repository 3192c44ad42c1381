// A frame unlike the one before it: a cut in a clip or a looped bag, a camera bumped or re-aimed.
// The boxes of the last person search then point at where somebody stood in another picture; held
// or followed onto this frame they crop background (or a bystander) and read its gesture as the
// user's. The recognizer forgets the people it tracked and searches such a frame at once.
//
// The test is cheap on purpose (a 40x30 grey thumbnail, ~0.1 ms): the mean absolute difference of
// the thumbnails of two frames in a row, in grey levels. Measured on 30 Hz footage: real pedestrian
// clips and rendered clips between cuts 0.2-3.1, the rendered clips' cuts 15.6-53.
#pragma once

#include <opencv2/core.hpp>

namespace urgr {

class SceneCutDetector {
 public:
  /// `threshold`: grey levels (0..255) of mean absolute difference; 0 switches the test off. Throws
  /// urgr::Error outside [0, 255] or when not finite.
  explicit SceneCutDetector(double threshold = 8.0);

  /// Whether `bgr` (8-bit, 1 or 3 channels) is a cut from the frame given before; the first frame,
  /// and one of another size, are cuts. Never when off, nor for a frame it cannot read (empty, another
  /// type: the recognizer refuses those itself; the previous frame stays the reference).
  bool isCut(const cv::Mat& bgr);

  /// The difference isCut() measured last (grey levels; 0 for the first frame).
  double lastDifference() const { return last_difference_; }
  bool enabled() const { return threshold_ > 0; }

  /// Forgets the previous frame: the next one is a cut.
  void reset();

 private:
  double threshold_;
  double last_difference_ = 0;
  cv::Size frame_size_;
  cv::Mat small_, thumbnail_, previous_;  // reused: nothing is allocated per frame after the first
};

}  // namespace urgr
