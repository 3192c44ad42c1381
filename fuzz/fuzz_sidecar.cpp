// libFuzzer target: model sidecar JSON -> ModelSidecar::parse and the model loaders.
#include "fuzz_dirs.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  urgr_fuzz::fuzzSidecar(data, size, urgr_fuzz::modelDirsFromEnvironment());
  return 0;
}
