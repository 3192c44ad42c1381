// Which model file each recognizer stage runs: one manifest in the models folder (recognizer.json)
// names the recognizer that ships, so the node, the nodelet, every launch file and every tool run the
// same stages without flags. A stage the manifest leaves empty is off; a file named explicitly (a
// node parameter, a tool's flag) replaces the manifest's choice and must load.
//
//   {"format": "urgr-recognizer-manifest", "version": 1,
//    "detector_model": "person_detector.onnx", "hqnet_model": "", "classifier_model": "",
//    "hand_locator_model": "hand_locator.onnx", "hand_classifier_model": "hand_classifier.onnx",
//    "pose_model": "pose_estimator.onnx", "hand_landmarks_model": "hand_landmarks.onnx",
//    "hand_quick_read": {"hand_locator_model": "single_locator/hand_locator.onnx",
//                        "hand_classifier_model": "single_locator/hand_classifier.onnx", "min_confidence": 0.95}}
//
// Paths are relative to the manifest's folder. The keys are the node's model parameters;
// hand_landmarks_model may be absent (off), and so may hand_quick_read (the hand stage's quick read,
// RecognizerConfig::hand_quick_*: its threshold belongs to the pair it was chosen for).
#pragma once

#include <optional>
#include <string>
#include <vector>

#include "urgr/perception/recognizer.hpp"

namespace urgr {

/// The manifest's file name inside a models folder.
inline constexpr const char* kRecognizerManifest = "recognizer.json";

/// Model paths asked for explicitly. nullopt: take the manifest's; "" or "none": the stage is off;
/// anything else: that file. classifier_model, hand_locator_model and hand_classifier_model are one
/// group, the gesture model: any of them given replaces the manifest's gesture model as a whole.
struct ModelOverrides {
  std::optional<std::string> detector_model, hqnet_model, classifier_model, hand_locator_model, hand_classifier_model,
      pose_model, hand_landmarks_model;
  /// false: the manifest's hand quick read is off (the hand stage reads every frame). A replaced
  /// gesture model (any of the three above given) goes without it whatever this says.
  std::optional<bool> hand_quick_read;
};

struct ModelSelection {
  std::string detector_model, hqnet_model, classifier_model, hand_locator_model, hand_classifier_model, pose_model,
      hand_landmarks_model;
  std::string hand_quick_locator_model, hand_quick_classifier_model;  // empty: no quick read
  double hand_quick_min_confidence = 0;
  /// One line per stage saying which file it runs and where that came from, or why it is off.
  std::vector<std::string> notes;
  /// Where the stages came from: the manifest's path, or the folder read by file name.
  std::string origin;

  void applyTo(RecognizerConfig& config) const;
};

/// The stages for `models_dir` (its recognizer.json; a folder without one: the files it holds by
/// their usual names, gvit.onnx before the hand stage; pose_estimator.onnx) with `overrides` on top.
/// A pose switched off takes the manifest's hand landmarks with it (they read the hand it shows). Throws urgr::Error
/// naming the manifest for a malformed one or one that names a file that does not exist.
ModelSelection selectModels(const std::string& models_dir, const ModelOverrides& overrides);

}  // namespace urgr
