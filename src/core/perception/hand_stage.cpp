#include "urgr/perception/hand_stage.hpp"

#include <algorithm>
#include <cmath>
#include <sstream>
#include <utility>

#include "urgr/perception/crop.hpp"
#include "urgr/common/error.hpp"
#include "urgr/models/onnx_net.hpp"

namespace urgr {
namespace {

using nlohmann::json;

[[noreturn]] void fail(const ModelSidecar& sidecar, const std::string& what) {
  throw Error("model sidecar " + sidecar.path + ": " + what);
}

const json& block(const ModelSidecar& sidecar, const char* key) {
  if (!sidecar.raw.contains(key) || !sidecar.raw[key].is_object()) {
    fail(sidecar, std::string("missing the \"") + key + "\" block");
  }
  return sidecar.raw[key];
}

int positiveInt(const ModelSidecar& sidecar, const json& object, const char* key, const std::string& where) {
  if (!object.contains(key) || !object[key].is_number_integer() || object[key].get<long long>() <= 0 ||
      object[key].get<long long>() > 1 << 20) {
    fail(sidecar, "\"" + where + key + "\" must be a positive integer, got " +
                      (object.contains(key) ? object[key].dump() : std::string("nothing")));
  }
  return object[key].get<int>();
}

std::string requireText(const ModelSidecar& sidecar, const json& object, const char* key, const std::string& where,
                        const std::string& expected = "") {
  if (!object.contains(key) || !object[key].is_string() || object[key].get<std::string>().empty()) {
    fail(sidecar, "\"" + where + key + "\" must be a non-empty string");
  }
  const std::string value = object[key].get<std::string>();
  if (!expected.empty() && value != expected) {
    fail(sidecar, "\"" + where + key + "\" must be \"" + expected + "\", got \"" + value + "\"");
  }
  return value;
}

void requireModel(const ModelSidecar& sidecar, const std::string& model) {
  if (sidecar.model != model) fail(sidecar, "\"model\" must be \"" + model + "\", got \"" + sidecar.model + "\"");
  if (sidecar.classes.empty()) fail(sidecar, "has no \"classes\"");
}

std::vector<float> values(const cv::Mat& tensor) {
  const float* p = tensor.ptr<float>();
  return std::vector<float>(p, p + tensor.total());
}

constexpr const char* kProbePattern = "urgr_probe_v1";

LocatorProbe readLocatorProbe(const ModelSidecar& sidecar, const json& probe, int feature_size) {
  const std::string where = "inputs.person_features.locator_probe.";
  if (!probe.is_object()) fail(sidecar, "\"inputs.person_features.locator_probe\" must be an object");
  const std::string pattern = requireText(sidecar, probe, "pattern", where);
  if (pattern != kProbePattern) {
    fail(sidecar, "\"" + where + "pattern\" \"" + pattern + "\" is not one this build draws (\"" + kProbePattern + "\")");
  }
  if (!probe.contains("tolerance") || !probe["tolerance"].is_number() || !(probe["tolerance"].get<double>() > 0.0) ||
      !(probe["tolerance"].get<double>() < 1.0)) {
    fail(sidecar, "\"" + where + "tolerance\" must be a number in (0, 1)");
  }
  LocatorProbe out;
  out.tolerance = probe["tolerance"].get<double>();
  if (!probe.contains("features") || !probe["features"].is_array() ||
      probe["features"].size() != static_cast<std::size_t>(feature_size)) {
    fail(sidecar, "\"" + where + "features\" must be " + std::to_string(feature_size) +
                      " numbers (inputs.person_features.size)");
  }
  for (const json& v : probe["features"]) {
    if (!v.is_number() || !std::isfinite(v.get<double>())) fail(sidecar, "\"" + where + "features\" must be finite numbers");
    out.features.push_back(v.get<float>());
  }
  return out;
}

}  // namespace

cv::Mat locatorProbeImage(cv::Size size) {
  cv::Mat image(size, CV_8UC3);
  for (int y = 0; y < size.height; ++y) {
    auto* row = image.ptr<cv::Vec3b>(y);
    for (int x = 0; x < size.width; ++x) {
      for (int c = 0; c < 3; ++c) row[x][c] = static_cast<unsigned char>((3 * x + 5 * y + 80 * c) % 256);
    }
  }
  return image;
}

HandLocator::HandLocator(const std::string& onnx_path)
    : sidecar_(ModelSidecar::load(ModelSidecar::pathFor(onnx_path))), net_(loadOnnxNet(onnx_path, sidecar_)) {
  requireModel(sidecar_, "hand_locator");
  const json& output = block(sidecar_, "output");
  requireText(sidecar_, output, "kind", "output.", "hand_heatmap");
  // Read by name, in this order, whatever order the sidecar lists them in.
  for (const char* name : {"heatmap", "logits", "features"}) {
    if (std::find(sidecar_.output_names.begin(), sidecar_.output_names.end(), name) == sidecar_.output_names.end()) {
      fail(sidecar_, std::string("\"output.names\" must list the outputs heatmap, logits, features; \"") + name +
                         "\" is missing");
    }
    output_names_.push_back(name);
  }
  grid_ = positiveInt(sidecar_, output, "grid", "output.");
  feature_size_ = positiveInt(sidecar_, output, "features", "output.");
  readTrainedSrFront();
  // Run once now: a graph that does not fit its sidecar must fail at start-up, naming the files.
  const auto outputs = forwardTensors(cv::Mat(inputSize(), CV_8UC3, cv::Scalar::all(127)));
  const std::size_t expected[] = {static_cast<std::size_t>(grid_) * static_cast<std::size_t>(grid_),
                                  sidecar_.classes.size(), static_cast<std::size_t>(feature_size_)};
  for (std::size_t i = 0; i < 3; ++i) {
    if (outputs[i].total() != expected[i]) {
      throw Error("hand locator " + sidecar_.onnx_file + ": output \"" + output_names_[i] + "\" has " +
                  std::to_string(outputs[i].total()) + " values but its sidecar " + sidecar_.path + " implies " +
                  std::to_string(expected[i]));
    }
  }
}

void HandLocator::readTrainedSrFront() {
  // training.sr_front (train_hand.py --sr-model): absent in sidecars from before the option, which
  // were all trained on unrestored crops.
  const json& raw = sidecar_.raw;
  if (!raw.contains("training") || !raw["training"].is_object() || !raw["training"].contains("sr_front")) return;
  const json& front = raw["training"]["sr_front"];
  if (!front.is_object() || !front.contains("model") || !front["model"].is_string()) {
    fail(sidecar_, "\"training.sr_front.model\" must be a string (none or hqnet)");
  }
  const std::string model = front["model"].get<std::string>();
  if (model == "hqnet") {
    trained_behind_hqnet_ = true;
  } else if (model == "bicubic") {
    fail(sidecar_, "the locator was trained behind a bicubic resize (training.sr_front.model \"bicubic\"), which the "
                   "runtime does not do; export one trained with --sr-model none or hqnet");
  } else if (model != "none") {
    fail(sidecar_, "\"training.sr_front.model\" must be none or hqnet, got \"" + model + "\"");
  }
}

std::vector<cv::Mat> HandLocator::forwardTensors(const cv::Mat& crop_bgr) { return forwardBlob(sidecar_.makeBlob(crop_bgr)); }

std::vector<cv::Mat> HandLocator::forwardBlob(const cv::Mat& blob) {
  std::vector<cv::Mat> outputs;
  try {
    net_.setInput(blob, sidecar_.input.name);
    net_.forward(outputs, output_names_);
  } catch (const cv::Exception& e) {
    throw Error("hand locator " + sidecar_.onnx_file + ": inference failed; does " + sidecar_.path +
                " describe this graph? (" + e.msg + ")");
  }
  // forward() may hand back views of the net's buffers; the next frame would overwrite them.
  for (cv::Mat& output : outputs) output = output.clone();
  return outputs;
}

std::vector<cv::Mat> HandLocator::forwardWithMirrorImage(const cv::Mat& blob) {
  if (sidecar_.input.max_batch != 1) return forwardBlob(withMirrorImage(blob));
  // A graph that takes one image at a time: two passes, each output laid out as the batch's would be.
  const std::vector<cv::Mat> crop = forwardBlob(blob), mirror = forwardBlob(mirrorImage(blob));
  std::vector<cv::Mat> pair(crop.size());
  for (std::size_t i = 0; i < crop.size(); ++i) {
    if (crop[i].type() != CV_32F || mirror[i].type() != CV_32F || crop[i].total() != mirror[i].total()) {
      throw Error("hand locator " + sidecar_.onnx_file + ": output \"" + output_names_[i] +
                  "\" differs in type or size between the crop and its mirror image");
    }
    const auto row = [](const cv::Mat& m) {
      return cv::Mat(1, static_cast<int>(m.total()), CV_32F, const_cast<float*>(m.ptr<float>()));
    };
    cv::vconcat(row(crop[i]), row(mirror[i]), pair[i]);
  }
  return pair;
}

namespace {

// The frame point at grid coordinates (u, v) (cell (row, col)'s centre is (col + 0.5, row + 0.5)) of a
// grid x grid heat map spread over crop_region.
cv::Point2d gridPoint(double u, double v, int grid, const cv::Rect& crop_region) {
  return {crop_region.x + u / grid * crop_region.width, crop_region.y + v / grid * crop_region.height};
}

}  // namespace

cv::Point2d HandLocator::cellCentre(int cell, const cv::Rect& crop_region) const {
  return gridPoint(cell % grid_ + 0.5, cell / grid_ + 0.5, grid_, crop_region);
}

namespace {

// heatPeakPoint() once the heat map is known to be G*G finite values and `cell` its first maximum.
cv::Point2d peakPointAt(const std::vector<float>& heatmap, int grid, int cell, const cv::Rect& crop_region,
                        int window_radius) {
  const int row = cell / grid;
  const int col = cell % grid;
  double u = col + 0.5;
  double v = row + 0.5;
  if (window_radius > 0) {
    const double peak = heatmap[static_cast<std::size_t>(cell)];
    double total = 0, sum_u = 0, sum_v = 0;
    for (int r = std::max(0, row - window_radius); r <= std::min(grid - 1, row + window_radius); ++r) {
      for (int c = std::max(0, col - window_radius); c <= std::min(grid - 1, col + window_radius); ++c) {
        // The softmax over the grid up to a factor that cancels in the mean; <= 1, so no overflow.
        const double weight = std::exp(static_cast<double>(heatmap[static_cast<std::size_t>(r * grid + c)]) - peak);
        total += weight;
        sum_u += weight * (c + 0.5);
        sum_v += weight * (r + 0.5);
      }
    }
    u = sum_u / total;  // total >= 1: the peak cell's own weight
    v = sum_v / total;
  }
  return gridPoint(u, v, grid, crop_region);
}

}  // namespace

cv::Point2d heatPeakPoint(const std::vector<float>& heatmap, int grid, const cv::Rect& crop_region, int window_radius) {
  if (grid <= 0 || heatmap.size() != static_cast<std::size_t>(grid) * static_cast<std::size_t>(grid)) {
    throw Error("heat map peak: " + std::to_string(heatmap.size()) + " values for a grid of " + std::to_string(grid));
  }
  if (window_radius < 0) throw Error("heat map peak: window radius must be >= 0, got " + std::to_string(window_radius));
  for (float v : heatmap) {
    if (!std::isfinite(v)) throw Error("heat map peak: non-finite heat map");
  }
  const int cell = static_cast<int>(std::max_element(heatmap.begin(), heatmap.end()) - heatmap.begin());
  return peakPointAt(heatmap, grid, cell, crop_region, window_radius);
}

std::vector<float> withHandPrior(const std::vector<float>& heatmap, int grid, const cv::Rect& crop_region,
                                 double box_height, const HandPrior& prior) {
  if (grid <= 0 || heatmap.size() != static_cast<std::size_t>(grid) * static_cast<std::size_t>(grid)) {
    throw Error("hand prior: " + std::to_string(heatmap.size()) + " heat values for a grid of " + std::to_string(grid));
  }
  if (prior.hands.size() != prior.weights.size()) {
    throw Error("hand prior: " + std::to_string(prior.hands.size()) + " hands but " +
                std::to_string(prior.weights.size()) + " weights");
  }
  if (!(prior.gain >= 0) || !std::isfinite(prior.gain)) throw Error("hand prior: gain must be a finite number >= 0");
  const double sigma = prior.sigma_over_box_height * box_height;
  if (!(prior.sigma_over_box_height > 0) || !std::isfinite(sigma) || !(sigma > 0)) {
    throw Error("hand prior: sigma_over_box_height and the box height must be finite and > 0");
  }
  std::vector<float> out = heatmap;
  if (prior.gain == 0) return out;
  std::vector<std::pair<cv::Point2d, double>> hands;  // the finite ones, weights clamped to [0, 1]
  for (std::size_t k = 0; k < prior.hands.size(); ++k) {
    const cv::Point2f& hand = prior.hands[k];
    const double weight = std::clamp(static_cast<double>(prior.weights[k]), 0.0, 1.0);
    if (std::isfinite(hand.x) && std::isfinite(hand.y) && std::isfinite(weight)) hands.emplace_back(hand, weight);
  }
  for (int row = 0; row < grid; ++row) {
    for (int col = 0; col < grid; ++col) {
      const cv::Point2d centre = gridPoint(col + 0.5, row + 0.5, grid, crop_region);
      double bump = 0;
      for (const auto& [hand, weight] : hands) {
        const cv::Point2d d = centre - hand;
        bump = std::max(bump, weight * std::exp(-d.dot(d) / (2 * sigma * sigma)));
      }
      out[static_cast<std::size_t>(row * grid + col)] += static_cast<float>(prior.gain * bump);
    }
  }
  return out;
}

HandLocation HandLocator::locate(const cv::Mat& crop_bgr, const cv::Rect& crop_region, int window_radius,
                                 bool mirror_average) {
  if (crop_region.empty()) throw Error("hand locator: empty crop region");
  if (window_radius < 0) throw Error("hand locator: window radius must be >= 0, got " + std::to_string(window_radius));
  const cv::Mat blob = sidecar_.makeBlob(crop_bgr);
  std::vector<float> heatmap, person_logits, features;
  if (!mirror_average) {
    const std::vector<cv::Mat> outputs = forwardBlob(blob);
    heatmap = values(outputs[0]);
    person_logits = values(outputs[1]);
    features = values(outputs[2]);
  } else {
    const std::vector<cv::Mat> outputs = forwardWithMirrorImage(blob);
    const std::size_t sizes[] = {static_cast<std::size_t>(grid_) * static_cast<std::size_t>(grid_),
                                 sidecar_.classes.size(), static_cast<std::size_t>(feature_size_)};
    for (std::size_t i = 0; i < 3; ++i) {
      if (outputs[i].total() != 2 * sizes[i]) {
        throw Error("hand locator " + sidecar_.onnx_file + ": a batch of two gave " +
                    std::to_string(outputs[i].total()) + " values of \"" + output_names_[i] + "\", not 2 x " +
                    std::to_string(sizes[i]) + " (the mirror read needs a graph that takes a batch)");
      }
    }
    // Sample 0 is the crop, sample 1 its mirror image; the mirror's heat map goes back column j <-> G-1-j.
    const float* heat = outputs[0].ptr<float>();
    heatmap.resize(sizes[0]);
    for (int row = 0; row < grid_; ++row) {
      for (int col = 0; col < grid_; ++col) {
        heatmap[static_cast<std::size_t>(row * grid_ + col)] =
            0.5f * (heat[row * grid_ + col] + heat[sizes[0] + static_cast<std::size_t>(row * grid_ + (grid_ - 1 - col))]);
      }
    }
    const auto mean = [](const cv::Mat& pair, std::size_t size) {
      const float* p = pair.ptr<float>();
      std::vector<float> out(size);
      for (std::size_t i = 0; i < size; ++i) out[i] = 0.5f * (p[i] + p[size + i]);
      return out;
    };
    person_logits = mean(outputs[1], sizes[1]);
    features = mean(outputs[2], sizes[2]);
  }
  for (float v : heatmap) {
    if (!std::isfinite(v)) throw Error("hand locator " + sidecar_.onnx_file + ": non-finite heat map");
  }
  HandLocation location;
  const auto peak = std::max_element(heatmap.begin(), heatmap.end());  // the first of equal maxima
  location.cell = static_cast<int>(peak - heatmap.begin());
  double sum = 0;
  for (float v : heatmap) sum += std::exp(static_cast<double>(v) - *peak);
  location.confidence = static_cast<float>(1.0 / sum);
  location.centre = peakPointAt(heatmap, grid_, location.cell, crop_region, window_radius);
  location.person_logits = std::move(person_logits);
  location.features = std::move(features);
  location.heatmap = std::move(heatmap);
  return location;
}

HandClassifier::HandClassifier(const std::string& onnx_path)
    : sidecar_(ModelSidecar::load(ModelSidecar::pathFor(onnx_path))), net_(loadOnnxNet(onnx_path, sidecar_)) {
  requireModel(sidecar_, "hand_classifier");
  if (sidecar_.output_kind != "class_logits") {
    fail(sidecar_, "\"output.kind\" must be \"class_logits\", got \"" + sidecar_.output_kind + "\"");
  }
  output_name_ = sidecar_.output_names.empty() ? std::string() : sidecar_.output_names.front();
  if (sidecar_.input.width != sidecar_.input.height) {
    fail(sidecar_, "the hand crop is square: \"input.width\" and \"input.height\" must be equal");
  }
  const json& hand_crop = block(sidecar_, "hand_crop");
  requireText(sidecar_, hand_crop, "rule", "hand_crop.", "square_side_over_box_height");
  const std::string centre = requireText(sidecar_, hand_crop, "centre", "hand_crop.");
  if (centre == "hand_locator_window_mean") {
    centre_window_radius_ = positiveInt(sidecar_, hand_crop, "window_radius", "hand_crop.");
  } else if (centre != "hand_locator_argmax") {
    fail(sidecar_, "\"hand_crop.centre\" must be \"hand_locator_argmax\" or \"hand_locator_window_mean\", got \"" +
                       centre + "\"");
  }
  requireText(sidecar_, hand_crop, "border", "hand_crop.", "replicate");
  if (hand_crop.contains("locator_mirror_average")) {  // absent in sidecars that predate it: no
    if (!hand_crop["locator_mirror_average"].is_boolean()) {
      fail(sidecar_, "\"hand_crop.locator_mirror_average\" must be true or false, got " +
                         hand_crop["locator_mirror_average"].dump());
    }
    locator_mirror_average_ = hand_crop["locator_mirror_average"].get<bool>();
  }
  if (!hand_crop.contains("side_over_box_height") || !hand_crop["side_over_box_height"].is_number() ||
      !(hand_crop["side_over_box_height"].get<double>() > 0.0) || !(hand_crop["side_over_box_height"].get<double>() <= 10.0)) {
    fail(sidecar_, "\"hand_crop.side_over_box_height\" must be a number in (0, 10]");
  }
  side_over_box_height_ = hand_crop["side_over_box_height"].get<double>();
  const json& inputs = block(sidecar_, "inputs");
  if (!inputs.contains("person_features") || !inputs["person_features"].is_object()) {
    fail(sidecar_, "missing \"inputs.person_features\"");
  }
  features_input_ = requireText(sidecar_, inputs["person_features"], "name", "inputs.person_features.");
  feature_size_ = positiveInt(sidecar_, inputs["person_features"], "size", "inputs.person_features.");
  if (inputs["person_features"].contains("locator_probe")) {
    locator_probe_ = readLocatorProbe(sidecar_, inputs["person_features"]["locator_probe"], feature_size_);
  }
  rawScores(cv::Mat(inputSize(), inputSize(), CV_8UC3, cv::Scalar::all(127)),
            std::vector<float>(static_cast<std::size_t>(feature_size_), 0.0f));
}

std::vector<float> HandClassifier::rawScores(const cv::Mat& hand_bgr, const std::vector<float>& person_features) {
  if (person_features.size() != static_cast<std::size_t>(feature_size_)) {
    throw Error("hand classifier " + sidecar_.onnx_file + ": takes " + std::to_string(feature_size_) +
                " person features, got " + std::to_string(person_features.size()));
  }
  cv::Mat out;
  try {
    net_.setInput(sidecar_.makeBlob(hand_bgr), sidecar_.input.name);
    net_.setInput(cv::Mat(1, feature_size_, CV_32F, const_cast<float*>(person_features.data())).clone(), features_input_);
    out = output_name_.empty() ? net_.forward() : net_.forward(output_name_);
  } catch (const cv::Exception& e) {
    throw Error("hand classifier " + sidecar_.onnx_file + ": inference failed; does " + sidecar_.path +
                " describe this graph? (" + e.msg + ")");
  }
  if (out.total() != sidecar_.classes.size()) {
    throw Error("hand classifier " + sidecar_.onnx_file + ": produced " + std::to_string(out.total()) +
                " scores but its sidecar lists " + std::to_string(sidecar_.classes.size()) + " classes");
  }
  return values(out);
}

GestureScores HandClassifier::classify(const cv::Mat& hand_bgr, const std::vector<float>& person_features) {
  return scoresFromOutput(rawScores(hand_bgr, person_features), sidecar_.classes, true,
                          "hand classifier " + sidecar_.onnx_file);
}

MirrorRead mirrorReadFromName(const std::string& name) {
  if (name == "model") return MirrorRead::kAsModel;
  if (name == "on") return MirrorRead::kOn;
  if (name == "off") return MirrorRead::kOff;
  throw Error("hand_mirror_read must be \"model\" (as the hand classifier's sidecar says), \"on\" or \"off\", got \"" +
              name + "\"");
}

const char* mirrorReadName(MirrorRead read) {
  switch (read) {
    case MirrorRead::kOn: return "on";
    case MirrorRead::kOff: return "off";
    case MirrorRead::kAsModel: break;
  }
  return "model";
}

HandStage::HandStage(const std::string& locator_onnx, const std::string& classifier_onnx, MirrorRead mirror_read)
    : locator_(locator_onnx), classifier_(classifier_onnx) {
  mirror_read_ = mirror_read == MirrorRead::kAsModel ? classifier_.locatorMirrorAverage() : mirror_read == MirrorRead::kOn;
  if (locator_.featureSize() != classifier_.featureSize()) {
    throw Error("hand stage: the hand locator " + locator_.sidecar().path + " gives " +
                std::to_string(locator_.featureSize()) + " features but the hand classifier " +
                classifier_.sidecar().path + " takes " + std::to_string(classifier_.featureSize()) +
                " person_features: export the two from one training run");
  }
  if (const auto& probe = classifier_.locatorProbe()) {
    // The classifier reads this locator's features: they must be the ones it was fused on.
    const std::vector<float> features =
        locator_.locate(locatorProbeImage(locator_.inputSize()), cv::Rect(cv::Point(0, 0), locator_.inputSize()), 0, false)
            .features;
    double largest = 1.0, difference = 0.0;
    for (float v : probe->features) largest = std::max(largest, std::abs(static_cast<double>(v)));
    for (std::size_t i = 0; i < features.size(); ++i) {
      difference = std::max(difference, std::abs(static_cast<double>(features[i]) - probe->features[i]));
    }
    const double allowed = probe->tolerance * largest;
    if (!(difference <= allowed)) {
      std::ostringstream what;
      what << "hand stage: the hand classifier " << classifier_.sidecar().path << " was fused for another hand locator than "
           << locator_.sidecar().onnx_file << ": on its locator probe their features differ by " << difference
           << " (allowed " << allowed << "); use the locator it was exported with, or fuse the classifier for this one "
           << "(training/fuse_hand.py --locator ...) and export both";
      throw Error(what.str());
    }
    pair_checked_ = true;
  }
  if (2 * classifier_.centreWindowRadius() + 1 > locator_.grid()) {
    throw Error("hand stage: the hand classifier " + classifier_.sidecar().path + " takes centres of a window of radius " +
                std::to_string(classifier_.centreWindowRadius()) + " cells, wider than the hand locator " +
                locator_.sidecar().path + "'s " + std::to_string(locator_.grid()) + "-cell grid");
  }
  if (mirror_read_) {
    // The mirror read runs the locator on a batch of two: a graph that cannot must fail at start-up,
    // and the first frame should not pay for the reshape.
    const cv::Mat grey(locator_.inputSize(), CV_8UC3, cv::Scalar::all(127));
    locator_.locate(grey, cv::Rect(cv::Point(0, 0), grey.size()), 0, true);
  }
}

FramePart HandStage::keepFramePart(const cv::Mat& frame, const cv::Rect& crop_region, double box_height) const {
  // The hand square is centred in the crop region, so it reaches at most one side (+ rounding) past it.
  const int reach = handRegionAt({0, 0}, box_height).width + 1;
  const cv::Rect grown(crop_region.x - reach, crop_region.y - reach, crop_region.width + 2 * reach,
                       crop_region.height + 2 * reach);
  const cv::Rect kept = grown & cv::Rect(cv::Point(0, 0), frame.size());
  if (kept.empty()) throw Error("hand stage: the crop region lies outside the frame");
  return {frame(kept).clone(), kept.tl(), frame.size()};
}

cv::Rect HandStage::handRegionAt(const cv::Point2d& centre, double box_height) const {
  return handRegion(centre, box_height, classifier_.sideOverBoxHeight());
}

std::pair<cv::Point2d, int> HandStage::priorPeak(const HandLocation& location, const cv::Rect& crop_region,
                                                 double box_height, const HandPrior& prior) const {
  if (!prior.active()) return {location.centre, location.cell};
  const std::vector<float> heat = withHandPrior(location.heatmap, locator_.grid(), crop_region, box_height, prior);
  const int cell = static_cast<int>(std::max_element(heat.begin(), heat.end()) - heat.begin());
  return {peakPointAt(heat, locator_.grid(), cell, crop_region, classifier_.centreWindowRadius()), cell};
}

LocatedHand HandStage::locateHand(const cv::Mat& person_crop, const cv::Rect& crop_region, double box_height,
                                  const FramePart& frame_part, std::optional<cv::Point2f> centre,
                                  const HandPrior& prior) {
  LocatedHand hand;
  hand.location = locator_.locate(person_crop, crop_region, classifier_.centreWindowRadius(), mirror_read_);
  hand.centred_on_given = centre && std::isfinite(centre->x) && std::isfinite(centre->y);
  if (!hand.centred_on_given && prior.active()) {
    const auto [point, cell] = priorPeak(hand.location, crop_region, box_height, prior);
    hand.prior_moved = cell != hand.location.cell;
    hand.location.centre = point;
    hand.location.cell = cell;
  }
  hand.region = handRegionAt(hand.centred_on_given ? cv::Point2d(*centre) : cv::Point2d(hand.location.centre), box_height);
  hand.crop = cropHand(frame_part.pixels, hand.region, classifier_.inputSize(), frame_part.origin, frame_part.frame_size);
  return hand;
}

GestureScores HandStage::classify(const LocatedHand& hand) {
  return classifier_.classify(hand.crop, hand.location.features);
}

std::string HandStage::describe() const {
  std::ostringstream line;
  line << "hand stage: locator " << locator_.sidecar().onnx_file << " (" << locator_.grid() << "x" << locator_.grid()
       << " heat map, centre " << (classifier_.centreWindowRadius() > 0
                                        ? "window mean r=" + std::to_string(classifier_.centreWindowRadius())
                                        : std::string("arg-max cell"))
       << (mirror_read_ ? ", mean with its mirror image" : "")
       << (mirror_read_ != classifier_.locatorMirrorAverage()
               ? std::string(", mirror read ") + (mirror_read_ ? "on" : "off") + " by hand_mirror_read: the classifier was fused " +
                     (classifier_.locatorMirrorAverage() ? "with" : "without") + " it"
               : std::string())
       << ") -> hand crop " << classifier_.sideOverBoxHeight() << " x box height -> hand classifier "
       << classifier_.sidecar().onnx_file << " (" << classifier_.inputSize() << " px, " << classifier_.featureSize()
       << " person features; "
       << (pair_checked_ ? "fused for this locator (probe checked)"
                         : "pair NOT checked: the classifier sidecar records no locator probe (training/pair_hand_models.py)")
       << ")";
  return line.str();
}

}  // namespace urgr
