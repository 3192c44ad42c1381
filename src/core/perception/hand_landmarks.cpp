#include "urgr/perception/hand_landmarks.hpp"

#include <algorithm>
#include <cmath>
#include <optional>
#include <set>

#include <opencv2/dnn.hpp>
#include <opencv2/imgproc.hpp>

#include "urgr/common/error.hpp"
#include "urgr/models/onnx_net.hpp"

namespace urgr {
namespace {

using nlohmann::json;

constexpr const char* kOutputKind = "hand_landmarks_21";
constexpr int kLandmarks = 21;
// The outputs this decode reads, by the names the sidecar's "output.names" must hold.
constexpr const char* kLandmarkOutput = "landmarks";  // [1, 63]: 21 x (x, y, z), x and y in net-input pixels
constexpr const char* kPresenceOutput = "hand_flag";  // [1, 1]: sigmoid applied

[[noreturn]] void failSidecar(const std::string& path, const std::string& what) {
  throw Error("hand landmark sidecar " + path + ": " + what);
}

long roundHalfUp(double value) { return static_cast<long>(std::floor(value + 0.5)); }

}  // namespace

const Keypoint* HandLandmarks::find(const std::string& name) const {
  for (const Keypoint& point : points) {
    if (point.name == name) return &point;
  }
  return nullptr;
}

struct HandLandmarker::Impl {
  ModelSidecar sidecar;
  cv::dnn::Net net;
  std::vector<std::string> names;
  std::vector<std::pair<int, int>> bones;
  int size = 0;

  void readSidecar(const std::string& path) {
    sidecar = ModelSidecar::load(path);
    const json& doc = sidecar.raw;
    if (sidecar.model != "hand_landmarks") {
      failSidecar(path, "describes model \"" + sidecar.model + "\", not \"hand_landmarks\"");
    }
    if (sidecar.output_kind != kOutputKind) {
      failSidecar(path, "\"output.kind\" must be \"" + std::string(kOutputKind) + "\", got \"" + sidecar.output_kind + "\"");
    }
    if (sidecar.input.width != sidecar.input.height) failSidecar(path, "\"input\" must be square");
    size = sidecar.input.width;
    if (!doc.contains("landmarks") || !doc["landmarks"].is_array() || doc["landmarks"].size() != kLandmarks) {
      failSidecar(path, "\"landmarks\" must name the " + std::to_string(kLandmarks) + " landmarks in output order");
    }
    std::set<std::string> seen;
    for (const json& name : doc["landmarks"]) {
      if (!name.is_string() || name.get<std::string>().empty() || !seen.insert(name.get<std::string>()).second) {
        failSidecar(path, "\"landmarks\" holds " + name.dump() + ", not a new name");
      }
      names.push_back(name.get<std::string>());
    }
    if (doc.contains("skeleton")) {
      for (const json& bone : doc["skeleton"]) {
        if (!bone.is_array() || bone.size() != 2 || !bone[0].is_number_integer() || !bone[1].is_number_integer() ||
            bone[0].get<int>() < 0 || bone[0].get<int>() >= kLandmarks || bone[1].get<int>() < 0 ||
            bone[1].get<int>() >= kLandmarks) {
          failSidecar(path, "\"skeleton\" holds " + bone.dump() + ", not a pair of landmark indices");
        }
        bones.emplace_back(bone[0].get<int>(), bone[1].get<int>());
      }
    }
    for (const char* needed : {kLandmarkOutput, kPresenceOutput}) {
      if (std::find(sidecar.output_names.begin(), sidecar.output_names.end(), needed) == sidecar.output_names.end()) {
        failSidecar(path, "\"output.names\" must include \"" + std::string(needed) + "\"");
      }
    }
  }

  /// The square a crop reads, in whole frame pixels, and the net-input-index -> frame-index affine map
  /// (the inverse of the sampling).
  struct Square {
    double left = 0, top = 0;
    long side = 0;
    cv::Matx23d net_to_frame;
  };

  /// The square for `centre`, `side`, `up`; nothing for the inputs estimate() reads as no hand.
  std::optional<Square> square(const cv::Mat& bgr, cv::Point2f centre, float side, cv::Point2f up) const {
    if (bgr.empty() || bgr.type() != CV_8UC3) throw Error("hand landmarks: expects a non-empty 8-bit BGR image");
    if (!std::isfinite(centre.x) || !std::isfinite(centre.y) || !std::isfinite(side) || !(side >= 2.0f) ||
        !std::isfinite(up.x) || !std::isfinite(up.y) || std::hypot(up.x, up.y) < 1e-6) {
      return std::nullopt;
    }
    // A square larger than a few frames, or one that does not reach the frame, holds no hand to read
    // (and past these bounds its corner would not fit in an integer).
    const double limit = 4.0 * std::max(bgr.cols, bgr.rows);
    if (side > limit || std::abs(centre.x - bgr.cols / 2.0) > side / 2.0 + bgr.cols / 2.0 ||
        std::abs(centre.y - bgr.rows / 2.0) > side / 2.0 + bgr.rows / 2.0) {
      return std::nullopt;
    }
    Square sq;
    sq.side = std::max(1L, roundHalfUp(side));
    const long s = sq.side;
    sq.left = static_cast<double>(roundHalfUp(centre.x - s / 2.0));
    sq.top = static_cast<double>(roundHalfUp(centre.y - s / 2.0));
    const double norm = std::hypot(up.x, up.y);
    const double ux = up.x / norm, uy = up.y / norm;
    // R takes the net's up (0, -1) to `up`; about the square's centre.
    const double r00 = -uy, r01 = -ux, r10 = ux, r11 = -uy;
    const double k = static_cast<double>(s) / size;
    const double cx = sq.left + s / 2.0, cy = sq.top + s / 2.0;  // continuous (edge) coordinates
    // frame_continuous = c + R * (net_continuous * k - s/2); index = continuous - 0.5 on both sides.
    const double half = 0.5 * k - s / 2.0;
    sq.net_to_frame = cv::Matx23d(r00 * k, r01 * k, cx + r00 * half + r01 * half - 0.5,  //
                                  r10 * k, r11 * k, cy + r10 * half + r11 * half - 0.5);
    return sq;
  }

  /// The net input for `sq` (upright: `up` straight up).
  cv::Mat input(const cv::Mat& bgr, const Square& sq, bool upright) const {
    const long s = sq.side;
    cv::Mat out;
    if (upright) {
      // No turn: the square copied (black past the frame) and resized, as the converter's check crops.
      cv::Mat canvas(static_cast<int>(s), static_cast<int>(s), CV_8UC3, cv::Scalar::all(0));
      const cv::Rect rect(static_cast<int>(sq.left), static_cast<int>(sq.top), static_cast<int>(s), static_cast<int>(s));
      const cv::Rect inside = rect & cv::Rect(0, 0, bgr.cols, bgr.rows);
      if (!inside.empty()) bgr(inside).copyTo(canvas(inside - rect.tl()));
      if (s == size) return canvas;
      cv::resize(canvas, out, cv::Size(size, size), 0, 0, s < size ? cv::INTER_CUBIC : cv::INTER_AREA);
      return out;
    }
    cv::warpAffine(bgr, out, cv::Mat(sq.net_to_frame), cv::Size(size, size),
                   (s < size ? cv::INTER_CUBIC : cv::INTER_LINEAR) | cv::WARP_INVERSE_MAP, cv::BORDER_CONSTANT,
                   cv::Scalar::all(0));
    return out;
  }
};

HandLandmarker::HandLandmarker(const std::string& onnx_path) : impl_(std::make_unique<Impl>()) {
  impl_->readSidecar(ModelSidecar::pathFor(onnx_path));
  impl_->net = loadOnnxNet(onnx_path, impl_->sidecar);
  // One pass now: a graph whose outputs do not fit the sidecar fails at start-up, naming the file.
  estimate(cv::Mat(impl_->size, impl_->size, CV_8UC3, cv::Scalar::all(127)),
           cv::Point2f(impl_->size / 2.0f, impl_->size / 2.0f), static_cast<float>(impl_->size));
}

HandLandmarker::~HandLandmarker() = default;
HandLandmarker::HandLandmarker(HandLandmarker&&) noexcept = default;
HandLandmarker& HandLandmarker::operator=(HandLandmarker&&) noexcept = default;

cv::Mat HandLandmarker::netInput(const cv::Mat& bgr, cv::Point2f centre, float side, cv::Point2f up) const {
  const auto sq = impl_->square(bgr, centre, side, up);
  return sq ? impl_->input(bgr, *sq, up.x == 0.0f && up.y < 0.0f) : cv::Mat();
}

HandLandmarks HandLandmarker::estimate(const cv::Mat& bgr, cv::Point2f centre, float side, cv::Point2f up) {
  HandLandmarks result;
  const auto sq = impl_->square(bgr, centre, side, up);
  if (!sq) return result;
  const cv::Mat input = impl_->input(bgr, *sq, up.x == 0.0f && up.y < 0.0f);
  std::vector<cv::Mat> outputs;
  const std::vector<std::string> wanted = {kLandmarkOutput, kPresenceOutput};
  try {
    impl_->net.setInput(impl_->sidecar.makeBlob(input), impl_->sidecar.input.name);
    impl_->net.forward(outputs, wanted);
  } catch (const cv::Exception& e) {
    throw Error("hand landmarks " + impl_->sidecar.onnx_file + ": the net failed: " + e.what());
  }
  if (outputs.size() != 2 || outputs[0].total() != 3 * kLandmarks || outputs[1].total() != 1 ||
      outputs[0].depth() != CV_32F || outputs[1].depth() != CV_32F) {
    throw Error("hand landmarks " + impl_->sidecar.onnx_file + ": outputs do not have the shapes its sidecar declares "
                "(landmarks [1, 63], hand_flag [1, 1])");
  }
  const float* xyz = outputs[0].ptr<float>();
  result.presence = outputs[1].ptr<float>()[0];
  if (!std::isfinite(result.presence)) {
    throw Error("hand landmarks " + impl_->sidecar.onnx_file + ": a non-finite hand presence");
  }
  const cv::Matx23d& map = sq->net_to_frame;
  result.centre = cv::Point2f(static_cast<float>(sq->left + sq->side / 2.0), static_cast<float>(sq->top + sq->side / 2.0));
  result.side = static_cast<float>(sq->side);
  result.up = up;
  for (int i = 0; i < kLandmarks; ++i) {
    // Net-input continuous coordinates -> net pixel index -> frame pixel index (= pixel-centre coordinates).
    const double nx = xyz[3 * i] - 0.5, ny = xyz[3 * i + 1] - 0.5;
    Keypoint point;
    point.name = impl_->names[static_cast<std::size_t>(i)];
    point.point = cv::Point2f(static_cast<float>(map(0, 0) * nx + map(0, 1) * ny + map(0, 2)),
                              static_cast<float>(map(1, 0) * nx + map(1, 1) * ny + map(1, 2)));
    point.score = result.presence;
    result.points.push_back(point);
  }
  return result;
}

const std::vector<std::string>& HandLandmarker::landmarkNames() const { return impl_->names; }
const std::vector<std::pair<int, int>>& HandLandmarker::bones() const { return impl_->bones; }
const ModelSidecar& HandLandmarker::sidecar() const { return impl_->sidecar; }

}  // namespace urgr
