// libFuzzer target: person boxes at and beyond the frame edges -> cropRegion / cropUser.
#include "core_targets.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  urgr_fuzz::fuzzCrop(data, size);
  return 0;
}
