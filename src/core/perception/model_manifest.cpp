#include "urgr/perception/model_manifest.hpp"

#include <filesystem>
#include <fstream>
#include <iterator>
#include <sstream>

#include <nlohmann/json.hpp>

#include "urgr/common/error.hpp"

namespace urgr {
namespace {

namespace fs = std::filesystem;
using nlohmann::json;

constexpr const char* kKeys[] = {"detector_model", "hqnet_model", "classifier_model", "hand_locator_model",
                                 "hand_classifier_model", "pose_model", "hand_landmarks_model"};
constexpr std::size_t kKeyCount = std::size(kKeys);
// Keys a manifest may leave out (stages added after version 1 was first written): absent = off.
constexpr std::size_t kFirstOptionalKey = 6;

struct Stages {
  std::string detector, hqnet, classifier, locator, hand, pose, landmarks;
  std::string quick_locator, quick_classifier;  // the hand stage's quick read ("hand_quick_read")
  double quick_min_confidence = 0;
};

Stages readManifest(const fs::path& path) {
  std::ifstream in(path);
  if (!in) throw Error("model manifest " + path.string() + ": cannot be opened");
  std::stringstream text;
  text << in.rdbuf();
  json doc;
  try {
    doc = json::parse(text.str());
  } catch (const json::exception& e) {
    throw Error("model manifest " + path.string() + ": not valid JSON (" + e.what() + ")");
  }
  const auto fail = [&](const std::string& what) { throw Error("model manifest " + path.string() + ": " + what); };
  if (!doc.is_object() || doc.value("format", json()) != "urgr-recognizer-manifest") {
    fail("\"format\" must be \"urgr-recognizer-manifest\"");
  }
  if (doc.value("version", json()) != 1) fail("unsupported \"version\" (this build reads version 1)");
  const auto file_at = [&](const json& object, const std::string& key) {
    if (!object[key].is_string()) fail("\"" + key + "\" must be a file name or \"\"");
    const std::string file = object[key].get<std::string>();
    if (file.empty()) return file;
    const fs::path resolved = fs::path(file).is_absolute() ? fs::path(file) : path.parent_path() / file;
    if (!fs::is_regular_file(resolved)) fail("\"" + key + "\" names " + resolved.string() + ", which does not exist");
    return resolved.string();
  };
  Stages stages;
  // In kKeys' order.
  std::string* const fields[kKeyCount] = {&stages.detector, &stages.hqnet, &stages.classifier, &stages.locator,
                                          &stages.hand,     &stages.pose,  &stages.landmarks};
  for (std::size_t i = 0; i < kKeyCount; ++i) {
    if (!doc.contains(kKeys[i])) {
      if (i >= kFirstOptionalKey) continue;
      fail(std::string("missing \"") + kKeys[i] + "\" (\"\" for a stage that does not ship)");
    }
    *fields[i] = file_at(doc, kKeys[i]);
  }
  if (doc.contains("hand_quick_read")) {
    // Optional: {"hand_locator_model": F, "hand_classifier_model": F, "min_confidence": C}.
    const json& quick = doc["hand_quick_read"];
    if (!quick.is_object()) fail("\"hand_quick_read\" must be an object (hand_locator_model, hand_classifier_model, min_confidence)");
    for (const char* key : {"hand_locator_model", "hand_classifier_model", "min_confidence"}) {
      if (!quick.contains(key)) fail(std::string("\"hand_quick_read\" lacks \"") + key + "\"");
    }
    stages.quick_locator = file_at(quick, "hand_locator_model");
    stages.quick_classifier = file_at(quick, "hand_classifier_model");
    if (stages.quick_locator.empty() || stages.quick_classifier.empty()) {
      fail("\"hand_quick_read\" names no file (leave the key out where no quick read ships)");
    }
    const json& c = quick["min_confidence"];
    if (!c.is_number() || !(c.get<double>() > 0 && c.get<double>() <= 1)) {
      fail("\"hand_quick_read.min_confidence\" must be a number in (0, 1], got " + c.dump());
    }
    stages.quick_min_confidence = c.get<double>();
    if (stages.locator.empty()) fail("\"hand_quick_read\" reads ahead of the hand stage, which the manifest leaves off");
  }
  return stages;
}

// A folder without a manifest (a training run's output, a lab's own models): the usual file names.
Stages byPresence(const fs::path& dir) {
  const auto present = [&](const char* name) {
    const fs::path p = dir / name;
    return fs::is_regular_file(p) ? p.string() : std::string();
  };
  Stages s;
  s.detector = present("person_detector.onnx");
  s.hqnet = present("hqnet.onnx");
  s.classifier = present("gvit.onnx");
  s.locator = present("hand_locator.onnx");
  s.hand = present("hand_classifier.onnx");
  s.pose = present("pose_estimator.onnx");
  s.landmarks = present("hand_landmarks.onnx");
  if (!s.classifier.empty() || s.locator.empty() || s.hand.empty()) s.locator = s.hand = std::string();
  return s;
}

std::string explicitPath(const std::string& value) { return value == "none" ? std::string() : value; }

}  // namespace

void ModelSelection::applyTo(RecognizerConfig& config) const {
  config.detector_model = detector_model;
  config.hqnet_model = hqnet_model;
  config.classifier_model = classifier_model;
  config.hand_locator_model = hand_locator_model;
  config.hand_classifier_model = hand_classifier_model;
  config.pose_model = pose_model;
  config.hand_landmarks_model = hand_landmarks_model;
  config.hand_quick_locator_model = hand_quick_locator_model;
  config.hand_quick_classifier_model = hand_quick_classifier_model;
  config.hand_quick_min_confidence = hand_quick_min_confidence;
}

ModelSelection selectModels(const std::string& models_dir, const ModelOverrides& overrides) {
  const fs::path manifest = fs::path(models_dir) / kRecognizerManifest;
  const bool has_manifest = fs::exists(manifest);
  const Stages chosen = has_manifest ? readManifest(manifest) : byPresence(models_dir);
  const std::string origin = has_manifest ? manifest.string() : models_dir + " (no " + kRecognizerManifest + ": by file name)";

  ModelSelection s;
  s.origin = origin;
  const auto stage = [&](const char* what, const std::optional<std::string>& given, const std::string& listed,
                         std::string& out) {
    if (given) {
      out = explicitPath(*given);
      s.notes.push_back(std::string(what) + (out.empty() ? ": off (asked for)" : ": " + out + " (asked for)"));
    } else {
      out = listed;
      s.notes.push_back(std::string(what) + (out.empty() ? ": off, none ships in " + origin : ": " + out));
    }
  };
  stage("person detector", overrides.detector_model, chosen.detector, s.detector_model);
  stage("HQ-Net", overrides.hqnet_model, chosen.hqnet, s.hqnet_model);
  stage("body pose", overrides.pose_model, chosen.pose, s.pose_model);
  if (s.pose_model.empty() && !overrides.hand_landmarks_model && !chosen.landmarks.empty()) {
    // The landmarks read the hand the pose shows: with the pose off they go too (asked for explicitly
    // without a pose, they stay an error of the recognizer's configuration).
    s.notes.push_back("hand landmarks: off (they read the hand the body pose shows, and the pose is off)");
  } else {
    stage("hand landmarks", overrides.hand_landmarks_model, chosen.landmarks, s.hand_landmarks_model);
  }
  if (overrides.classifier_model || overrides.hand_locator_model || overrides.hand_classifier_model) {
    s.classifier_model = explicitPath(overrides.classifier_model.value_or(""));
    s.hand_locator_model = explicitPath(overrides.hand_locator_model.value_or(""));
    s.hand_classifier_model = explicitPath(overrides.hand_classifier_model.value_or(""));
    if (!s.classifier_model.empty()) {
      s.notes.push_back("gesture classifier: " + s.classifier_model + " (asked for)");
    } else if (!s.hand_locator_model.empty() || !s.hand_classifier_model.empty()) {
      s.notes.push_back("gesture classifier: the hand stage, " + s.hand_locator_model + " + " + s.hand_classifier_model +
                        " (asked for)");
    } else {
      s.notes.push_back("gesture classifier: off (asked for)");
    }
    // The quick read's threshold was chosen for the manifest's pair: another gesture model goes without it.
    if (!chosen.quick_locator.empty()) {
      s.notes.push_back("hand quick read: off (it belongs to the manifest's hand stage, which a model flag replaced)");
    }
  } else {
    s.classifier_model = chosen.classifier;
    s.hand_locator_model = chosen.locator;
    s.hand_classifier_model = chosen.hand;
    if (!s.classifier_model.empty()) {
      s.notes.push_back("gesture classifier: " + s.classifier_model);
    } else if (!s.hand_locator_model.empty() || !s.hand_classifier_model.empty()) {
      s.notes.push_back("gesture classifier: the hand stage, " + s.hand_locator_model + " + " + s.hand_classifier_model);
    } else {
      s.notes.push_back("gesture classifier: off, none ships in " + origin);
    }
    if (!chosen.quick_locator.empty()) {
      if (overrides.hand_quick_read.value_or(true)) {
        s.hand_quick_locator_model = chosen.quick_locator;
        s.hand_quick_classifier_model = chosen.quick_classifier;
        s.hand_quick_min_confidence = chosen.quick_min_confidence;
        std::ostringstream note;
        note << "hand quick read: " << s.hand_quick_locator_model << " + " << s.hand_quick_classifier_model
             << ", its answer stands at a top probability of " << s.hand_quick_min_confidence
             << " or more, else the hand stage reads the frame";
        s.notes.push_back(note.str());
      } else {
        s.notes.push_back("hand quick read: off (asked for): the hand stage reads every frame");
      }
    }
  }
  return s;
}

}  // namespace urgr
