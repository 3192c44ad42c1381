#include "urgr/onnx_net.hpp"

#include <fstream>

#include "urgr/error.hpp"

namespace urgr {

cv::dnn::Net loadOnnxNet(const std::string& onnx_path) {
  if (!std::ifstream(onnx_path).good()) {
    throw Error("model file " + onnx_path + ": missing or unreadable");
  }
  cv::dnn::Net net;
  try {
    net = cv::dnn::readNetFromONNX(onnx_path);
  } catch (const cv::Exception& e) {
    throw Error("model file " + onnx_path + ": not a usable ONNX graph (" + e.msg + ")");
  }
  if (net.empty()) throw Error("model file " + onnx_path + ": OpenCV loaded an empty network");
  net.setPreferableBackend(cv::dnn::DNN_BACKEND_OPENCV);
  net.setPreferableTarget(cv::dnn::DNN_TARGET_CPU);
  return net;
}

}  // namespace urgr
