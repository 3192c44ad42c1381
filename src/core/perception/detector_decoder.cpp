#include "urgr/perception/detector_decoder.hpp"

#include <map>
#include <mutex>

#include "urgr/common/error.hpp"

namespace urgr {
namespace {

struct Registry {
  std::mutex mutex;
  std::map<std::string, DetectorDecoderFactory> factories;
};

// Built on first use: decoder files register during static initialisation, in any order.
Registry& registry() {
  static Registry instance;
  return instance;
}

std::string joined(const std::vector<std::string>& kinds) {
  std::string out;
  for (const std::string& kind : kinds) out += (out.empty() ? "\"" : ", \"") + kind + "\"";
  return out.empty() ? "none" : out;
}

}  // namespace

bool registerDetectorDecoder(const std::string& kind, DetectorDecoderFactory factory) {
  if (kind.empty()) throw Error("detector decoder: the output kind must not be empty");
  if (!factory) throw Error("detector decoder \"" + kind + "\": no factory");
  Registry& r = registry();
  std::lock_guard<std::mutex> lock(r.mutex);
  if (!r.factories.emplace(kind, std::move(factory)).second) {
    throw Error("detector decoder \"" + kind + "\" is registered twice");
  }
  return true;
}

std::vector<std::string> detectorDecoderKinds() {
  Registry& r = registry();
  std::lock_guard<std::mutex> lock(r.mutex);
  std::vector<std::string> kinds;
  for (const auto& entry : r.factories) kinds.push_back(entry.first);
  return kinds;
}

std::unique_ptr<DetectorDecoder> makeDetectorDecoder(const ModelSidecar& sidecar) {
  DetectorDecoderFactory factory;
  {
    Registry& r = registry();
    std::lock_guard<std::mutex> lock(r.mutex);
    const auto found = r.factories.find(sidecar.output_kind);
    if (found != r.factories.end()) factory = found->second;
  }
  if (!factory) {
    throw Error("person detector sidecar " + sidecar.path + ": output kind \"" + sidecar.output_kind +
                "\" has no decoder (known kinds: " + joined(detectorDecoderKinds()) + ")");
  }
  std::unique_ptr<DetectorDecoder> decoder = factory(sidecar);
  if (!decoder) throw Error("person detector sidecar " + sidecar.path + ": the \"" + sidecar.output_kind + "\" decoder made nothing");
  return decoder;
}

}  // namespace urgr
