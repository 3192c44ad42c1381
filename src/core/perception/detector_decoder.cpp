#include "urgr/perception/detector_decoder.hpp"

#include "urgr/common/error.hpp"
#include "urgr/common/registry.hpp"

namespace urgr {
namespace {

// Built on first use: decoder files register during static initialisation, in any order.
Registry<DetectorDecoderFactory>& registry() {
  static Registry<DetectorDecoderFactory> decoders("detector decoder");
  return decoders;
}

}  // namespace

bool registerDetectorDecoder(const std::string& kind, DetectorDecoderFactory factory) {
  registry().add(kind, std::move(factory));
  return true;
}

std::vector<std::string> detectorDecoderKinds() { return registry().names(); }

std::unique_ptr<DetectorDecoder> makeDetectorDecoder(const ModelSidecar& sidecar) {
  const DetectorDecoderFactory factory = registry().find(sidecar.output_kind);
  if (!factory) {
    throw Error("person detector sidecar " + sidecar.path + ": output kind \"" + sidecar.output_kind +
                "\" has no decoder (known kinds: " + registry().namesText() + ")");
  }
  std::unique_ptr<DetectorDecoder> decoder = factory(sidecar);
  if (!decoder) throw Error("person detector sidecar " + sidecar.path + ": the \"" + sidecar.output_kind + "\" decoder made nothing");
  return decoder;
}

}  // namespace urgr
