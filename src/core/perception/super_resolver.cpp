#include "urgr/perception/super_resolver.hpp"

#include <opencv2/imgproc.hpp>

#include "urgr/common/error.hpp"
#include "urgr/models/onnx_net.hpp"

namespace urgr {

SuperResolver::SuperResolver(const std::string& onnx_path)
    : sidecar_(ModelSidecar::load(ModelSidecar::pathFor(onnx_path))), net_(loadOnnxNet(onnx_path, sidecar_)) {
  const auto fail = [&](const std::string& what) { throw Error("HQ-Net sidecar " + sidecar_.path + ": " + what); };
  if (sidecar_.output_kind != "image") fail("\"output.kind\" must be \"image\"");
  output_ = sidecar_.input;
  try {
    const auto& out = sidecar_.raw.at("output");
    output_.width = out.value("width", sidecar_.input.width);
    output_.height = out.value("height", sidecar_.input.height);
    if (out.contains("color_order")) {
      const std::string order = out["color_order"].get<std::string>();
      if (order != "RGB" && order != "BGR") fail("\"output.color_order\" must be \"RGB\" or \"BGR\"");
      output_.color_order = order == "RGB" ? ColorOrder::Rgb : ColorOrder::Bgr;
    }
    output_.scale = out.value("scale", sidecar_.input.scale);
    if (out.contains("mean")) output_.mean = out["mean"].get<std::array<double, 3>>();
    if (out.contains("std")) output_.std = out["std"].get<std::array<double, 3>>();
    if (!(output_.scale > 0) || output_.width <= 0 || output_.height <= 0) fail("bad \"output\" size or scale");
    const auto& preprocess = sidecar_.raw.value("preprocess", nlohmann::json::object());
    if (preprocess.contains("canny")) {
      const auto& c = preprocess["canny"];
      CannySpec spec;
      spec.input_name = c.value("input", std::string("edges"));
      spec.gaussian_sigma = c.value("gaussian_sigma", 1.4);
      spec.low = c.value("low", 0.1);
      spec.high = c.value("high", 0.3);
      if (!(spec.gaussian_sigma > 0) || !(spec.low >= 0) || !(spec.high > spec.low) || spec.high > 1) {
        fail("\"preprocess.canny\" needs gaussian_sigma > 0 and 0 <= low < high <= 1");
      }
      canny_ = spec;
    }
  } catch (const nlohmann::json::exception& e) {
    fail(std::string("a field has the wrong type (") + e.what() + ")");
  }
  for (const auto& name : sidecar_.output_names) output_names_.emplace_back(name);
  // Run once now: a graph that loads but does not fit its sidecar must fail at start-up, not per frame.
  enhance(cv::Mat(inputSize(), CV_8UC3, cv::Scalar::all(127)));
}

cv::Mat SuperResolver::cannyBlob(const cv::Mat& crop_bgr, const CannySpec& spec) {
  cv::Mat grey, blurred, edges;
  cv::cvtColor(crop_bgr, grey, cv::COLOR_BGR2GRAY);
  cv::GaussianBlur(grey, blurred, cv::Size(0, 0), spec.gaussian_sigma);
  cv::Canny(blurred, edges, spec.low * 255.0, spec.high * 255.0);
  cv::Mat as_float;
  edges.convertTo(as_float, CV_32F, 1.0 / 255.0);
  const int dims[] = {1, 1, edges.rows, edges.cols};
  cv::Mat blob(4, dims, CV_32F);
  as_float.copyTo(cv::Mat(edges.rows, edges.cols, CV_32F, blob.ptr<float>()));
  return blob;
}

void SuperResolver::setInputs(const cv::Mat& crop_bgr) {
  net_.setInput(sidecar_.makeBlob(crop_bgr), sidecar_.input.name);
  if (canny_) {
    cv::Mat sized = crop_bgr;
    if (crop_bgr.size() != inputSize()) {
      const bool shrinking = crop_bgr.cols > inputSize().width && crop_bgr.rows > inputSize().height;
      cv::resize(crop_bgr, sized, inputSize(), 0, 0, shrinking ? cv::INTER_AREA : cv::INTER_LINEAR);
    }
    net_.setInput(cannyBlob(sized, *canny_), canny_->input_name);
  }
}

std::vector<cv::Mat> SuperResolver::forwardTensors(const cv::Mat& crop_bgr) {
  setInputs(crop_bgr);
  std::vector<cv::Mat> outputs;
  if (output_names_.empty()) {
    outputs.push_back(net_.forward().clone());
  } else {
    net_.forward(outputs, output_names_);
  }
  return outputs;
}

cv::Mat SuperResolver::enhance(const cv::Mat& crop_bgr) {
  cv::Mat out;
  try {
    setInputs(crop_bgr);
    // Only the restored image: diagnostic outputs are not computed at run time.
    out = output_names_.empty() ? net_.forward() : net_.forward(output_names_.front());
  } catch (const cv::Exception& e) {
    throw Error("HQ-Net " + sidecar_.onnx_file + ": inference failed; does " + sidecar_.path +
                " describe this graph? (" + e.msg + ")");
  }
  if (out.dims != 4 || out.size[0] != 1 || out.size[1] != 3 || out.size[2] != output_.height ||
      out.size[3] != output_.width) {
    throw Error("HQ-Net " + sidecar_.onnx_file + ": output shape differs from its sidecar's \"output\"");
  }
  // Undo the normalisation: pixel = (y * std + mean) / scale, then interleave and reorder to BGR.
  std::vector<cv::Mat> planes(3);
  for (int c = 0; c < 3; ++c) {
    const cv::Mat plane(output_.height, output_.width, CV_32F, const_cast<float*>(out.ptr<float>(0, c)));
    plane.convertTo(planes[c], CV_8U, output_.std[c] / output_.scale, output_.mean[c] / output_.scale);
  }
  if (output_.color_order == ColorOrder::Rgb) std::swap(planes[0], planes[2]);
  cv::Mat bgr;
  cv::merge(planes, bgr);
  return bgr;
}

}  // namespace urgr
