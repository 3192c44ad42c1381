#include "urgr/models/model_sidecar.hpp"

#include <cstring>
#include <fstream>
#include <sstream>

#include <opencv2/dnn.hpp>
#include <opencv2/imgproc.hpp>

#include "urgr/common/error.hpp"

namespace urgr {
namespace {

using nlohmann::json;

[[noreturn]] void fail(const std::string& origin, const std::string& what) {
  throw Error("model sidecar " + origin + ": " + what);
}

const json& require(const json& object, const char* key, const std::string& origin,
                    const std::string& where) {
  if (!object.is_object() || !object.contains(key)) fail(origin, "missing \"" + where + key + "\"");
  return object.at(key);
}

int requirePositiveInt(const json& object, const char* key, const std::string& origin,
                       const std::string& where) {
  const json& value = require(object, key, origin, where);
  if (!value.is_number_integer() || value.get<long long>() <= 0 || value.get<long long>() > 16384) {
    fail(origin, "\"" + where + key + "\" must be an integer in 1..16384, got " + value.dump());
  }
  return value.get<int>();
}

std::array<double, 3> readTriple(const json& object, const char* key, std::array<double, 3> fallback,
                                 const std::string& origin, bool must_be_nonzero) {
  if (!object.contains(key)) return fallback;
  const json& value = object.at(key);
  if (!value.is_array() || value.size() != 3) {
    fail(origin, std::string("\"input.") + key + "\" must be an array of 3 numbers, got " + value.dump());
  }
  std::array<double, 3> out{};
  for (std::size_t i = 0; i < 3; ++i) {
    if (!value[i].is_number()) fail(origin, std::string("\"input.") + key + "\" holds a non-number");
    out[i] = value[i].get<double>();
    if (must_be_nonzero && !(out[i] != 0.0)) fail(origin, std::string("\"input.") + key + "\" holds a zero");
  }
  return out;
}

std::string folderOf(const std::string& path) {
  const auto slash = path.find_last_of('/');
  return slash == std::string::npos ? std::string() : path.substr(0, slash + 1);
}

}  // namespace

std::string ModelSidecar::pathFor(const std::string& onnx_path) {
  const auto dot = onnx_path.find_last_of('.');
  const auto slash = onnx_path.find_last_of('/');
  if (dot == std::string::npos || (slash != std::string::npos && dot < slash)) return onnx_path + ".json";
  return onnx_path.substr(0, dot) + ".json";
}

ModelSidecar ModelSidecar::load(const std::string& sidecar_path) {
  std::ifstream in(sidecar_path);
  if (!in) throw Error("model sidecar " + sidecar_path + ": cannot open (missing or unreadable)");
  std::stringstream text;
  text << in.rdbuf();
  ModelSidecar sidecar = parse(text.str(), sidecar_path);
  if (!sidecar.onnx_file.empty() && sidecar.onnx_file.front() != '/') {
    sidecar.onnx_file = folderOf(sidecar_path) + sidecar.onnx_file;
  }
  return sidecar;
}

ModelSidecar ModelSidecar::parse(const std::string& text, const std::string& origin) {
  json doc;
  try {
    doc = json::parse(text);
  } catch (const json::exception& e) {
    fail(origin, std::string("not valid JSON (") + e.what() + ")");
  }
  if (!doc.is_object()) fail(origin, "top level must be a JSON object");
  // Compared as JSON: a "format" of another type is the same error, not a json::type_error.
  if (!doc.contains("format") || doc["format"] != "urgr-model-sidecar") {
    fail(origin, "\"format\" must be \"urgr-model-sidecar\"");
  }
  if (!doc.contains("version") || !doc["version"].is_number_integer() || doc["version"].get<int>() != 1) {
    fail(origin, "unsupported \"version\" (this build reads version 1)");
  }

  ModelSidecar sidecar;
  sidecar.path = origin;
  sidecar.raw = doc;
  try {
    sidecar.model = require(doc, "model", origin, "").get<std::string>();
    sidecar.onnx_file = require(doc, "onnx", origin, "").get<std::string>();
    sidecar.onnx_sha256 = doc.value("onnx_sha256", std::string());

    const json& input = require(doc, "input", origin, "");
    sidecar.input.name = input.value("name", std::string());
    sidecar.input.width = requirePositiveInt(input, "width", origin, "input.");
    sidecar.input.height = requirePositiveInt(input, "height", origin, "input.");
    sidecar.input.channels = input.contains("channels") ? requirePositiveInt(input, "channels", origin, "input.") : 3;
    if (sidecar.input.channels != 3) fail(origin, "\"input.channels\" must be 3 (colour image input)");
    const std::string order = input.value("color_order", std::string("RGB"));
    if (order == "RGB") {
      sidecar.input.color_order = ColorOrder::Rgb;
    } else if (order == "BGR") {
      sidecar.input.color_order = ColorOrder::Bgr;
    } else {
      fail(origin, "\"input.color_order\" must be \"RGB\" or \"BGR\", got \"" + order + "\"");
    }
    if (input.value("layout", std::string("NCHW")) != "NCHW") fail(origin, "\"input.layout\" must be \"NCHW\"");
    if (input.contains("scale") && !input["scale"].is_number()) fail(origin, "\"input.scale\" must be a number");
    sidecar.input.scale = input.value("scale", 1.0);
    if (!(sidecar.input.scale > 0.0)) fail(origin, "\"input.scale\" must be positive");
    sidecar.input.mean = readTriple(input, "mean", {0, 0, 0}, origin, false);
    sidecar.input.std = readTriple(input, "std", {1, 1, 1}, origin, true);
    if (input.contains("max_batch")) sidecar.input.max_batch = requirePositiveInt(input, "max_batch", origin, "input.");

    if (doc.contains("output")) {
      const json& output = doc["output"];
      if (!output.is_object()) fail(origin, "\"output\" must be an object");
      sidecar.output_kind = output.value("kind", std::string());
      if (output.contains("names")) sidecar.output_names = output["names"].get<std::vector<std::string>>();
    }

    if (doc.contains("classes")) {
      const json& classes = doc["classes"];
      if (!classes.is_array() || classes.empty()) fail(origin, "\"classes\" must be a non-empty array of names");
      for (const json& name : classes) {
        const auto gesture = gestureFromName(name.get<std::string>());
        if (!gesture) fail(origin, "unknown class name " + name.dump() + " in \"classes\"");
        sidecar.classes.push_back(*gesture);
      }
    }

    if (doc.contains("crop")) {
      const json& crop = doc["crop"];
      if (!crop.is_object()) fail(origin, "\"crop\" must be an object");
      const std::string rule = crop.value("rule", std::string());
      if (rule == "diag_over_a") {  // the paper's rule: box + diag/a per side (classifiers, the hand locator)
        const json& a = require(crop, "a", origin, "crop.");
        if (!a.is_number() || !(a.get<double>() > 0.0)) fail(origin, "\"crop.a\" must be a positive number");
        sidecar.crop_a = a.get<double>();
      } else if (rule != "square_box") {  // square_box: the pose net's, read by PoseEstimator
        fail(origin, "\"crop.rule\" must be \"diag_over_a\" or \"square_box\"");
      }
    }
  } catch (const json::exception& e) {
    fail(origin, std::string("a field has the wrong type (") + e.what() + ")");
  }
  return sidecar;
}

cv::Mat ModelSidecar::makeBlob(const cv::Mat& bgr) const {
  if (bgr.empty() || bgr.type() != CV_8UC3) {
    throw Error("model " + model + ": expects a non-empty 8-bit 3-channel BGR image");
  }
  cv::Mat resized;
  const cv::Size size(input.width, input.height);
  if (bgr.size() == size) {
    resized = bgr;
  } else {
    const bool shrinking = bgr.cols > size.width && bgr.rows > size.height;
    cv::resize(bgr, resized, size, 0, 0, shrinking ? cv::INTER_AREA : cv::INTER_LINEAR);
  }
  cv::Mat ordered;
  if (input.color_order == ColorOrder::Rgb) {
    cv::cvtColor(resized, ordered, cv::COLOR_BGR2RGB);
  } else {
    ordered = resized;
  }
  // Per channel: (p * scale - mean) / std == p * (scale/std) - mean/std.
  cv::Mat as_float;
  ordered.convertTo(as_float, CV_32FC3);
  std::vector<cv::Mat> planes;
  cv::split(as_float, planes);
  for (int c = 0; c < 3; ++c) {
    planes[c].convertTo(planes[c], CV_32F, input.scale / input.std[c], -input.mean[c] / input.std[c]);
  }
  const int dims[] = {1, 3, input.height, input.width};
  cv::Mat blob(4, dims, CV_32F);
  for (int c = 0; c < 3; ++c) {
    cv::Mat plane(input.height, input.width, CV_32F, blob.ptr<float>(0, c));
    planes[c].copyTo(plane);
  }
  return blob;
}

namespace {

void requireSingleBlob(const cv::Mat& blob) {
  if (blob.dims != 4 || blob.size[0] != 1 || blob.type() != CV_32F) {
    throw Error("mirror read: expects a 1xCxHxW float blob");
  }
}

// Each H x W plane of `blob` flipped left-right into `target` (blob.total() floats).
void flipPlanesInto(const cv::Mat& blob, float* target) {
  const int height = blob.size[2];
  const int width = blob.size[3];
  const std::size_t plane = static_cast<std::size_t>(height) * static_cast<std::size_t>(width);
  for (std::size_t p = 0; p < blob.total() / plane; ++p) {
    const cv::Mat source(height, width, CV_32F, const_cast<float*>(blob.ptr<float>()) + p * plane);
    cv::Mat flipped(height, width, CV_32F, target + p * plane);
    cv::flip(source, flipped, 1);
  }
}

}  // namespace

cv::Mat mirrorImage(const cv::Mat& blob) {
  requireSingleBlob(blob);
  cv::Mat mirrored(blob.dims, blob.size.p, blob.type());
  flipPlanesInto(blob, mirrored.ptr<float>());
  return mirrored;
}

cv::Mat withMirrorImage(const cv::Mat& blob) {
  requireSingleBlob(blob);
  std::vector<int> shape(blob.size.p, blob.size.p + blob.dims);
  shape[0] = 2;
  cv::Mat pair(blob.dims, shape.data(), blob.type());
  std::memcpy(pair.ptr<float>(), blob.ptr<float>(), blob.total() * sizeof(float));
  flipPlanesInto(blob, pair.ptr<float>() + blob.total());
  return pair;
}

}  // namespace urgr
