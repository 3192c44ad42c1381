#include "urgr/models/onnx_net.hpp"

#include <fstream>
#include <iterator>
#include <vector>

#include "urgr/common/error.hpp"
#include "urgr/models/sha256.hpp"

namespace urgr {

std::string recordHashCommand(const std::string& onnx_path) {
  return "scripts/record_model_hash.py " + onnx_path;
}

void verifyModelBytes(std::string_view bytes, const std::string& onnx_path, const ModelSidecar& sidecar) {
  if (sidecar.onnx_sha256.empty()) {
    throw Error("model file " + onnx_path + ": its sidecar " + sidecar.path +
                " records no \"onnx_sha256\", so the file cannot be checked; record it with `" +
                recordHashCommand(onnx_path) + "`");
  }
  const std::string actual = sha256Hex(bytes);
  if (actual != sidecar.onnx_sha256) {
    throw Error("model file " + onnx_path + " does not match its sidecar " + sidecar.path + ": sha256 " + actual +
                ", the sidecar records " + sidecar.onnx_sha256 +
                " (a corrupted or truncated file, or one replaced without its sidecar). After a deliberate "
                "retrain, re-record the hash with `" + recordHashCommand(onnx_path) + "`");
  }
}

cv::dnn::Net loadOnnxNet(const std::string& onnx_path, const ModelSidecar& sidecar) {
  std::ifstream in(onnx_path, std::ios::binary);
  if (!in.good()) throw Error("model file " + onnx_path + ": missing or unreadable");
  // One read for both the check and the parse: the graph that runs is the one that was checked.
  const std::vector<uchar> bytes((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  if (in.bad()) throw Error("model file " + onnx_path + ": read error");
  verifyModelBytes(std::string_view(reinterpret_cast<const char*>(bytes.data()), bytes.size()), onnx_path, sidecar);
  cv::dnn::Net net;
  try {
    net = cv::dnn::readNetFromONNX(bytes);
  } catch (const cv::Exception& e) {
    throw Error("model file " + onnx_path + ": not a usable ONNX graph (" + e.msg + ")");
  }
  if (net.empty()) throw Error("model file " + onnx_path + ": OpenCV loaded an empty network");
  net.setPreferableBackend(cv::dnn::DNN_BACKEND_OPENCV);
  net.setPreferableTarget(cv::dnn::DNN_TARGET_CPU);
  return net;
}

}  // namespace urgr
