#include "urgr/perception/gesture_model.hpp"

#include <filesystem>

#include "urgr/common/error.hpp"
#include "urgr/common/registry.hpp"
#include "urgr/models/model_sidecar.hpp"

namespace urgr {
namespace {

// Built on first use: model files register during static initialisation, in any order.
Registry<GestureModelFactory>& registry() {
  static Registry<GestureModelFactory> models("gesture model");
  return models;
}

}  // namespace

FramePart GestureModel::keepFramePart(const cv::Mat&, const cv::Rect&, double) const { return {}; }

const char* quickReadName(QuickRead read) {
  switch (read) {
    case QuickRead::kAnswered:
      return "answered";
    case QuickRead::kPassedOn:
      return "passed_on";
    case QuickRead::kNone:
      break;
  }
  return "none";
}

bool registerGestureModel(const std::string& kind, GestureModelFactory factory) {
  registry().add(kind, std::move(factory));
  return true;
}

std::vector<std::string> gestureModelKinds() { return registry().names(); }

std::unique_ptr<GestureModel> makeGestureModel(const GestureModelFiles& files) {
  const std::string sidecar_path = ModelSidecar::pathFor(files.crop_model);
  if (!std::filesystem::exists(files.crop_model)) {
    throw Error("gesture model: " + files.crop_model + " does not exist");
  }
  if (!std::filesystem::exists(sidecar_path)) {
    throw Error("gesture model: " + files.crop_model + " has no sidecar " + sidecar_path +
                " (its output.kind says which gesture model it is)");
  }
  const ModelSidecar sidecar = ModelSidecar::load(sidecar_path);
  const GestureModelFactory factory = registry().find(sidecar.output_kind);
  if (!factory) {
    throw Error("gesture model: " + sidecar_path + " names output.kind \"" + sidecar.output_kind +
                "\", which no gesture model reads (known kinds: " + registry().namesText() + ")");
  }
  std::unique_ptr<GestureModel> model = factory(files);
  if (!model) throw Error("gesture model: the \"" + sidecar.output_kind + "\" factory made nothing for " + files.crop_model);
  return model;
}

}  // namespace urgr
