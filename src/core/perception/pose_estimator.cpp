#include "urgr/perception/pose_estimator.hpp"

#include <algorithm>
#include <cmath>
#include <fstream>
#include <limits>
#include <set>
#include <sstream>

#include <opencv2/dnn.hpp>
#include <opencv2/imgproc.hpp>

#include "urgr/common/error.hpp"
#include "urgr/models/onnx_net.hpp"

namespace urgr {
namespace {

using nlohmann::json;

constexpr const char* kOutputKind = "movenet_singlepose";
constexpr const char* kCropRule = "square_box";
// The roles of the four output maps, in the order the sidecar's "output.names" lists their names.
constexpr int kHeatmaps = 0;
constexpr int kCenter = 1;
constexpr int kRegression = 2;
constexpr int kOffsets = 3;
constexpr const char* kRoles[] = {"heatmaps", "center", "regression", "offsets"};

[[noreturn]] void failSidecar(const std::string& path, const std::string& what) {
  throw Error("pose estimator sidecar " + path + ": " + what);
}

const json& field(const json& object, const char* key, const std::string& path, const std::string& where) {
  if (!object.is_object() || !object.contains(key)) failSidecar(path, "missing \"" + where + key + "\"");
  return object.at(key);
}

double positiveNumber(const json& object, const char* key, const std::string& path, const std::string& where) {
  const json& value = field(object, key, path, where);
  if (!value.is_number() || !std::isfinite(value.get<double>()) || !(value.get<double>() > 0.0)) {
    failSidecar(path, "\"" + where + key + "\" must be a finite positive number, got " + value.dump());
  }
  return value.get<double>();
}

/// An array of `count` finite positive numbers (count 0: any non-zero length).
std::vector<double> positiveNumbers(const json& object, const char* key, std::size_t count, const std::string& path,
                                    const std::string& where) {
  const json& value = field(object, key, path, where);
  if (!value.is_array() || value.empty() || (count != 0 && value.size() != count)) {
    failSidecar(path, "\"" + where + key + "\" must be an array of " + std::to_string(count) + " numbers, got " +
                          value.dump());
  }
  std::vector<double> out;
  for (const json& item : value) {
    if (!item.is_number() || !std::isfinite(item.get<double>()) || !(item.get<double>() > 0.0)) {
      failSidecar(path, "\"" + where + key + "\" holds " + item.dump() + ", not a finite positive number");
    }
    out.push_back(item.get<double>());
  }
  return out;
}

int positiveInt(const json& value, const std::string& path, const std::string& what) {
  if (!value.is_number_integer() || value.get<long long>() <= 0 || value.get<long long>() > 4096) {
    failSidecar(path, what + " must be an integer in 1..4096, got " + value.dump());
  }
  return value.get<int>();
}

std::string readText(const std::string& path) {
  std::ifstream in(path);
  if (!in) throw Error("pose estimator sidecar " + path + ": cannot open (missing or unreadable)");
  std::stringstream text;
  text << in.rdbuf();
  return text.str();
}

std::string folderOf(const std::string& path) {
  const auto slash = path.find_last_of('/');
  return slash == std::string::npos ? std::string() : path.substr(0, slash + 1);
}

long roundHalfUp(double value) { return static_cast<long>(std::floor(value + 0.5)); }

}  // namespace

const Keypoint* Pose::find(std::string_view name) const {
  for (const Keypoint& keypoint : keypoints) {
    if (keypoint.name == name) return &keypoint;
  }
  return nullptr;
}

struct PoseEstimator::Impl {
  ModelSidecar sidecar;
  cv::dnn::Net net;
  std::string onnx_path;
  std::vector<std::string> keypoint_names;
  double crop_scale = 0;
  std::vector<std::string> outputs;            // ONNX output names, in role order (kHeatmaps, ...)
  std::vector<std::vector<int>> shapes;        // their shapes as the sidecar declares them
  int grid_h = 0, grid_w = 0;
  float distance_offset = 0;
  float scale_y = 0, scale_x = 0;

  /// Reads and checks everything pose-specific; ModelSidecar checks the common fields.
  void readSidecar(const std::string& path) {
    const std::string text = readText(path);
    json doc;
    try {
      doc = json::parse(text);
    } catch (const json::exception&) {
      sidecar = ModelSidecar::parse(text, path);  // throws naming the file and what is wrong
    }
    // The common fields are ModelSidecar's; the square crop is checked here, with its own messages.
    json common = doc;
    if (common.is_object()) common.erase("crop");
    sidecar = ModelSidecar::parse(common.dump(), path);
    sidecar.raw = doc;
    if (!sidecar.onnx_file.empty() && sidecar.onnx_file.front() != '/') {
      sidecar.onnx_file = folderOf(path) + sidecar.onnx_file;
    }
    if (sidecar.model != "pose_estimator") {
      failSidecar(path, "describes model \"" + sidecar.model + "\", not \"pose_estimator\"");
    }
    if (sidecar.input.width != sidecar.input.height) {
      failSidecar(path, "\"input\" must be square for the square crop, got " + std::to_string(sidecar.input.width) +
                            "x" + std::to_string(sidecar.input.height));
    }
    try {
      readKeypoints(doc, path);
      readCrop(doc, path);
      readOutput(doc, path);
    } catch (const json::exception& e) {
      failSidecar(path, std::string("a field has the wrong type (") + e.what() + ")");
    }
  }

  void readKeypoints(const json& doc, const std::string& path) {
    const json& names = field(doc, "keypoints", path, "");
    if (!names.is_array() || names.empty()) failSidecar(path, "\"keypoints\" must be a non-empty array of names");
    std::set<std::string> seen;
    for (const json& name : names) {
      if (!name.is_string() || name.get<std::string>().empty()) {
        failSidecar(path, "\"keypoints\" holds " + name.dump() + ", not a name");
      }
      if (!seen.insert(name.get<std::string>()).second) failSidecar(path, "\"keypoints\" names " + name.dump() + " twice");
      keypoint_names.push_back(name.get<std::string>());
    }
  }

  void readCrop(const json& doc, const std::string& path) {
    const json& crop = field(doc, "crop", path, "");
    const json& rule = field(crop, "rule", path, "crop.");
    if (rule != kCropRule) failSidecar(path, "\"crop.rule\" must be \"" + std::string(kCropRule) + "\", got " + rule.dump());
    crop_scale = positiveNumber(crop, "scale", path, "crop.");
    if (crop_scale > 4.0) failSidecar(path, "\"crop.scale\" must be at most 4, got " + std::to_string(crop_scale));
  }

  void readOutput(const json& doc, const std::string& path) {
    const json& output = field(doc, "output", path, "");
    const json& kind = field(output, "kind", path, "output.");
    if (kind != kOutputKind) {
      failSidecar(path, "\"output.kind\" must be \"" + std::string(kOutputKind) + "\", got " + kind.dump());
    }
    if (output.contains("layout") && output["layout"] != "NCHW") failSidecar(path, "\"output.layout\" must be \"NCHW\"");
    const json& names = field(output, "names", path, "output.");
    if (!names.is_array() || names.size() != 4) {
      failSidecar(path, "\"output.names\" must name the 4 maps (heatmaps, center, regression, offsets), got " +
                            names.dump());
    }
    for (const json& name : names) {
      if (!name.is_string()) failSidecar(path, "\"output.names\" holds a non-string");
      outputs.push_back(name.get<std::string>());
    }
    const int keypoints = positiveInt(field(output, "keypoint_count", path, "output."), path, "\"output.keypoint_count\"");
    if (static_cast<std::size_t>(keypoints) != keypoint_names.size()) {
      failSidecar(path, "\"keypoints\" names " + std::to_string(keypoint_names.size()) + " keypoints, but " +
                            "\"output.keypoint_count\" is " + std::to_string(keypoints));
    }
    const json& grid = field(output, "grid", path, "output.");
    if (!grid.is_array() || grid.size() != 2) failSidecar(path, "\"output.grid\" must be [height, width]");
    grid_h = positiveInt(grid[0], path, "\"output.grid\"[0]");
    grid_w = positiveInt(grid[1], path, "\"output.grid\"[1]");
    distance_offset = static_cast<float>(positiveNumber(output, "distance_offset", path, "output."));
    const auto scale = positiveNumbers(output, "coordinate_scale", 2, path, "output.");
    scale_y = static_cast<float>(scale[0]);
    scale_x = static_cast<float>(scale[1]);
    // Declared shapes: what the maps must be for this decode (checked against the graph at load).
    const int channels[] = {keypoints, 1, 2 * keypoints, 2 * keypoints};
    const json& declared = field(output, "shapes", path, "output.");
    for (int role = 0; role < 4; ++role) {
      const std::string where = "\"output.shapes\".\"" + outputs[role] + "\"";
      if (!declared.is_object() || !declared.contains(outputs[role])) failSidecar(path, "missing " + where);
      const json& shape = declared[outputs[role]];
      const std::vector<int> expected = {1, channels[role], grid_h, grid_w};
      std::vector<int> got;
      if (shape.is_array()) {
        for (const json& d : shape) got.push_back(d.is_number_integer() ? d.get<int>() : -1);
      }
      if (got != expected) {
        failSidecar(path, where + " (the " + kRoles[role] + " map) must be [1, " + std::to_string(channels[role]) +
                              ", " + std::to_string(grid_h) + ", " + std::to_string(grid_w) + "] for " +
                              std::to_string(keypoints) + " keypoints on the output.grid, got " + shape.dump());
      }
      shapes.push_back(expected);
    }
  }

  /// The square of whole pixels the net reads for `box`, or an empty rect when the box gives none.
  cv::Rect square(const cv::Mat& bgr, const cv::Rect2f& box) const {
    const double x = box.x, y = box.y, w = box.width, h = box.height;
    if (!std::isfinite(x) || !std::isfinite(y) || !std::isfinite(w) || !std::isfinite(h)) return {};
    // The box clipped to the image (a box reaching past the frame is cropped around what is visible).
    const double x0 = std::max(x, 0.0), y0 = std::max(y, 0.0);
    const double x1 = std::min(x + w, static_cast<double>(bgr.cols)), y1 = std::min(y + h, static_cast<double>(bgr.rows));
    if (!(x1 - x0 >= 2.0) || !(y1 - y0 >= 2.0)) return {};
    const long side = std::max(1L, roundHalfUp(std::max(x1 - x0, y1 - y0) * crop_scale));
    const long left = roundHalfUp((x0 + x1) / 2.0 - static_cast<double>(side) / 2.0);
    const long top = roundHalfUp((y0 + y1) / 2.0 - static_cast<double>(side) / 2.0);
    return {static_cast<int>(left), static_cast<int>(top), static_cast<int>(side), static_cast<int>(side)};
  }

  /// The input-size BGR image the net reads: `crop` of `bgr`, black outside it, resized (bicubic
  /// when upscaling, area averaging when shrinking).
  cv::Mat netInput(const cv::Mat& bgr, const cv::Rect& crop) const {
    cv::Mat canvas(crop.height, crop.width, CV_8UC3, cv::Scalar::all(0));
    const cv::Rect inside = crop & cv::Rect(0, 0, bgr.cols, bgr.rows);
    if (!inside.empty()) bgr(inside).copyTo(canvas(inside - crop.tl()));
    const int size = sidecar.input.width;
    if (crop.width == size) return canvas;
    cv::Mat resized;
    cv::resize(canvas, resized, cv::Size(size, size), 0, 0, crop.width < size ? cv::INTER_CUBIC : cv::INTER_AREA);
    return resized;
  }

  std::vector<cv::Mat> forward(const cv::Mat& input) {
    const cv::Mat blob = sidecar.makeBlob(input);
    std::vector<cv::Mat> results;
    try {
      net.setInput(blob, sidecar.input.name);
      net.forward(results, outputs);
    } catch (const cv::Exception& e) {
      throw Error("pose estimator " + onnx_path + ": inference failed (" + e.msg + ")");
    }
    for (int role = 0; role < 4; ++role) {
      const cv::Mat& map = results[static_cast<std::size_t>(role)];
      const std::vector<int> got(map.size.p, map.size.p + map.dims);
      if (map.type() != CV_32F || got != shapes[static_cast<std::size_t>(role)] || !map.isContinuous()) {
        std::string text;
        for (int d : got) text += (text.empty() ? "" : "x") + std::to_string(d);
        throw Error("pose estimator " + onnx_path + ": output \"" + outputs[role] + "\" has shape " + text +
                    ", not the one " + sidecar.path + " declares in \"output.shapes\"");
      }
    }
    return results;
  }

  /// MoveNet's own decoder (the ArgMax/GatherNd tail of the TF.js graph, cut off by the converter),
  /// in float like the graph: keypoint (y, x) normalised to the net input, and its score.
  void decode(const std::vector<cv::Mat>& maps, std::vector<cv::Vec3f>& out) const {
    const int cells = grid_h * grid_w;
    const float* heat = maps[kHeatmaps].ptr<float>();
    const float* center = maps[kCenter].ptr<float>();
    const float* reg = maps[kRegression].ptr<float>();
    const float* off = maps[kOffsets].ptr<float>();
    // The person centre: the first maximum of the centre map (already weighted by the graph's prior).
    int best = 0;
    for (int i = 1; i < cells; ++i) {
      if (center[i] > center[best]) best = i;
    }
    const int cy = best / grid_w, cx = best % grid_w;
    out.assign(keypoint_names.size(), cv::Vec3f());
    for (std::size_t k = 0; k < keypoint_names.size(); ++k) {
      const float* plane = heat + k * cells;
      const float ry = static_cast<float>(cy) + reg[(2 * k) * cells + best];
      const float rx = static_cast<float>(cx) + reg[(2 * k + 1) * cells + best];
      // The keypoint cell: heat map over (distance to the regressed position + offset), first maximum.
      int chosen = 0;
      float chosen_value = -std::numeric_limits<float>::infinity();
      for (int row = 0; row < grid_h; ++row) {
        const float dy = static_cast<float>(row) - ry;
        for (int col = 0; col < grid_w; ++col) {
          const float dx = static_cast<float>(col) - rx;
          const float value = plane[row * grid_w + col] / (std::sqrt(dy * dy + dx * dx) + distance_offset);
          if (value > chosen_value) {
            chosen_value = value;
            chosen = row * grid_w + col;
          }
        }
      }
      const int ky = chosen / grid_w, kx = chosen % grid_w;
      out[k] = cv::Vec3f((static_cast<float>(ky) + off[(2 * k) * cells + chosen]) * scale_y,
                         (static_cast<float>(kx) + off[(2 * k + 1) * cells + chosen]) * scale_x, plane[chosen]);
    }
  }

  Pose estimate(const cv::Mat& bgr, const cv::Rect2f& box) {
    if (bgr.empty() || bgr.type() != CV_8UC3) {
      throw Error("pose estimator: expects a non-empty 8-bit 3-channel BGR image");
    }
    Pose pose;
    const cv::Rect crop = square(bgr, box);
    if (crop.empty()) return pose;
    std::vector<cv::Vec3f> keypoints;
    decode(forward(netInput(bgr, crop)), keypoints);
    pose.crop = cv::Rect2f(crop);
    const float side = static_cast<float>(crop.width);
    for (std::size_t k = 0; k < keypoints.size(); ++k) {
      // Normalised to the crop's extent; -0.5 gives pixel-centre coordinates (pixel i covers i-0.5..i+0.5).
      pose.keypoints.push_back({keypoint_names[k],
                                cv::Point2f(static_cast<float>(crop.x) + keypoints[k][1] * side - 0.5f,
                                            static_cast<float>(crop.y) + keypoints[k][0] * side - 0.5f),
                                keypoints[k][2]});
    }
    return pose;
  }
};

PoseEstimator::PoseEstimator(const std::string& onnx_path) : impl_(std::make_unique<Impl>()) {
  impl_->readSidecar(ModelSidecar::pathFor(onnx_path));
  impl_->onnx_path = onnx_path;
  impl_->sidecar.onnx_file = onnx_path;  // the file we load, for messages
  impl_->net = loadOnnxNet(onnx_path, impl_->sidecar);
  const auto names = impl_->net.getUnconnectedOutLayersNames();
  for (const std::string& wanted : impl_->outputs) {
    if (std::find(names.begin(), names.end(), wanted) == names.end()) {
      throw Error("pose estimator " + onnx_path + ": the graph has no output \"" + wanted + "\" named by " +
                  impl_->sidecar.path + " (\"output.names\")");
    }
  }
  // Run once now, so that a graph that loads but cannot run, or whose maps are not the declared
  // shapes, fails at start-up rather than on the first person.
  const int size = impl_->sidecar.input.width;
  const cv::Mat blank(size, size, CV_8UC3, cv::Scalar::all(127));
  impl_->estimate(blank, cv::Rect2f(0, 0, static_cast<float>(size), static_cast<float>(size)));
}

PoseEstimator::~PoseEstimator() = default;
PoseEstimator::PoseEstimator(PoseEstimator&&) noexcept = default;
PoseEstimator& PoseEstimator::operator=(PoseEstimator&&) noexcept = default;

Pose PoseEstimator::estimate(const cv::Mat& bgr, const cv::Rect2f& box) { return impl_->estimate(bgr, box); }

cv::Mat PoseEstimator::netInput(const cv::Mat& bgr, const cv::Rect2f& box, cv::Rect2f* crop) const {
  if (bgr.empty() || bgr.type() != CV_8UC3) {
    throw Error("pose estimator: expects a non-empty 8-bit 3-channel BGR image");
  }
  const cv::Rect square = impl_->square(bgr, box);
  if (crop != nullptr) *crop = cv::Rect2f(square);
  if (square.empty()) return {};
  return impl_->netInput(bgr, square);
}

const std::vector<std::string>& PoseEstimator::keypointNames() const { return impl_->keypoint_names; }

const ModelSidecar& PoseEstimator::sidecar() const { return impl_->sidecar; }

}  // namespace urgr
