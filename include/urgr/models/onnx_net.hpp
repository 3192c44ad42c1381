// Loading an ONNX file into OpenCV DNN with errors a user can act on.
#pragma once

#include <string>
#include <string_view>

#include <opencv2/dnn.hpp>

#include "urgr/models/model_sidecar.hpp"

namespace urgr {

/// Reads `onnx_path` for the CPU backend, after checking that its bytes are the ones `sidecar`
/// describes (its "onnx_sha256"): a model that was corrupted, truncated or replaced by another
/// export without its sidecar would otherwise load and answer wrongly without a word. Throws
/// urgr::Error naming the file (and the sidecar) when it is missing, unreadable, does not match,
/// or is not a graph OpenCV can run.
cv::dnn::Net loadOnnxNet(const std::string& onnx_path, const ModelSidecar& sidecar);

/// Throws urgr::Error naming both files unless `bytes` (the content of `onnx_path`) hash to the
/// sidecar's "onnx_sha256". A sidecar without one is refused too: nothing could be checked.
void verifyModelBytes(std::string_view bytes, const std::string& onnx_path, const ModelSidecar& sidecar);

/// The command that re-records a model's hash in its sidecar after a deliberate retrain.
std::string recordHashCommand(const std::string& onnx_path);

}  // namespace urgr
