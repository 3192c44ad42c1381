#include "urgr/perception/gesture_model.hpp"

#include <filesystem>
#include <map>
#include <mutex>

#include "urgr/common/error.hpp"
#include "urgr/models/model_sidecar.hpp"

namespace urgr {
namespace {

// Function-local statics: registration runs during static initialisation of other files, in an
// order the language leaves open.
std::map<std::string, GestureModelFactory>& registry() {
  static std::map<std::string, GestureModelFactory> factories;
  return factories;
}

std::mutex& registryMutex() {
  static std::mutex mutex;
  return mutex;
}

std::string knownKinds() {
  std::string list;
  for (const std::string& kind : gestureModelKinds()) list += (list.empty() ? "" : ", ") + kind;
  return list.empty() ? "(none)" : list;
}

}  // namespace

FramePart GestureModel::keepFramePart(const cv::Mat&, const cv::Rect&, double) const { return {}; }

bool registerGestureModel(const std::string& kind, GestureModelFactory factory) {
  if (kind.empty() || !factory) throw Error("gesture model registry: a model needs a kind and a factory");
  std::lock_guard<std::mutex> lock(registryMutex());
  if (!registry().emplace(kind, std::move(factory)).second) {
    throw Error("gesture model registry: kind \"" + kind + "\" is registered twice");
  }
  return true;
}

std::vector<std::string> gestureModelKinds() {
  std::lock_guard<std::mutex> lock(registryMutex());
  std::vector<std::string> kinds;
  for (const auto& entry : registry()) kinds.push_back(entry.first);
  return kinds;
}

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
  GestureModelFactory factory;
  {
    std::lock_guard<std::mutex> lock(registryMutex());
    const auto found = registry().find(sidecar.output_kind);
    if (found != registry().end()) factory = found->second;
  }
  if (!factory) {
    throw Error("gesture model: " + sidecar_path + " names output.kind \"" + sidecar.output_kind +
                "\", which no gesture model reads (known kinds: " + knownKinds() + ")");
  }
  return factory(files);
}

}  // namespace urgr
