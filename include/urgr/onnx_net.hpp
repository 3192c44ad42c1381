// Loading an ONNX file into OpenCV DNN with errors a user can act on.
#pragma once

#include <string>

#include <opencv2/dnn.hpp>

namespace urgr {

/// Reads `onnx_path` for the CPU backend. Throws urgr::Error naming the file when it is missing,
/// unreadable or not a graph OpenCV can run.
cv::dnn::Net loadOnnxNet(const std::string& onnx_path);

}  // namespace urgr
