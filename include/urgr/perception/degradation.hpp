// The paper's degradation (section 3.3.1): J~ = F_compress(F_sharpen(F_smooth(J))), which turns a
// close-range crop into one that looks taken from far away. Training makes HQ-Net's input pairs with
// training/urgr_train/degradation.py; this is the same chain in C++ (bit-exact: same OpenCV calls),
// for tools that degrade recordings and for the parity test that keeps the two in step.
#pragma once

#include <opencv2/core.hpp>

namespace urgr {

/// 5x5 Gaussian (sigma from the kernel size), 3x3 sharpen [0,-1,0;-1,5,-1;0,-1,0], then JPEG encode
/// and decode at `jpeg_quality` (1..100). BGR 8-bit in and out. Throws urgr::Error on bad input.
cv::Mat degrade(const cv::Mat& bgr, int jpeg_quality);

}  // namespace urgr
