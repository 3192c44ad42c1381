// libFuzzer target: behaviour YAML -> parseBehaviorConfig and the state machine it configures.
#include "core_targets.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  urgr_fuzz::fuzzBehaviorYaml(data, size);
  return 0;
}
